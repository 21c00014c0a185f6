// The per-step training log (stageN_log.csv) the training-curve picture is drawn from: columns,
// values (learning rate included) and a resumed job keeping its earlier epochs.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "train_log.hpp"

namespace {

std::vector<std::string> read_lines(const std::string& path) {
  std::ifstream f(path);
  std::vector<std::string> out;
  for (std::string l; std::getline(f, l);) out.push_back(l);
  return out;
}

std::string temp_csv(const std::string& name) {
  const auto d = std::filesystem::temp_directory_path() / ("reloc_train_log_" + std::to_string(::getpid()));
  std::filesystem::create_directories(d);
  return (d / name).string();
}

}  // namespace

TEST(TrainLog, OneRowPerStepWithLossComponentsLearningRateAndTime) {
  const std::string path = temp_csv("a.csv");
  {
    reloc::trainer::TrainLog log(path, {"loss", "pose", "barlow"}, 0);
    log.add(1, 0, {3.5, 3.0, 0.5}, 1e-4, 0.25);
    log.add(1, 1, {2.5, 2.0, 0.5}, 2e-4, 0.5);
    log.add(2, 0, {1.5, 1.25, 0.25}, 5e-5, 0.75);
    log.flush();
    const auto m = log.last_epoch_means();
    ASSERT_EQ(m.size(), 3u);
    EXPECT_DOUBLE_EQ(m[0], 1.5);
  }
  EXPECT_EQ(read_lines(path),
            (std::vector<std::string>{"epoch,step,loss,pose,barlow,lr,time_s", "1,0,3.5,3,0.5,0.0001,0.25",
                                      "1,1,2.5,2,0.5,0.0002,0.5", "2,0,1.5,1.25,0.25,5e-05,0.75"}));
}

TEST(TrainLog, ResumeKeepsTheFinishedEpochsAndDropsThePartialOne) {
  const std::string path = temp_csv("b.csv");
  {
    reloc::trainer::TrainLog log(path, {"loss"}, 0);
    log.add(1, 0, {4.0}, 1e-3, 1.0);
    log.add(1, 1, {3.0}, 1e-3, 2.0);
    log.add(2, 0, {2.0}, 5e-4, 3.0);  // epoch 2 was interrupted
    log.flush();
  }
  {
    reloc::trainer::TrainLog log(path, {"loss"}, 1);
    log.add(2, 0, {2.5}, 5e-4, 3.5);
    log.flush();
  }
  EXPECT_EQ(read_lines(path), (std::vector<std::string>{"epoch,step,loss,lr,time_s", "1,0,4,0.001,1", "1,1,3,0.001,2",
                                                        "2,0,2.5,0.0005,3.5"}));
}

TEST(TrainLog, ResumeDropsRowsThatAreNotAllNumbers) {
  const std::string path = temp_csv("c.csv");
  std::ofstream(path) << "epoch,step,loss,lr,time_s\n1,0,4,0.001,1\n1,1,3x,0.001,2\n1,2,3,0.001\n";
  {
    reloc::trainer::TrainLog log(path, {"loss"}, 1);
    log.flush();
  }
  // "3x" and the short row are gone, not read as 3 and padded
  EXPECT_EQ(read_lines(path), (std::vector<std::string>{"epoch,step,loss,lr,time_s", "1,0,4,0.001,1"}));
}
