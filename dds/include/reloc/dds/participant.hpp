#pragma once
// DDS participant set-up shared by the server, the clients and the trainer service: the shipped
// XML profiles (dds/profiles/reloc_profiles.xml), profile selection, topic names, typed entities.
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/ContentFilteredTopic.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include "reloc/dds/checked_type.hpp"
#include <map>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>

#include "reloc/dds/security.hpp"

namespace CLI {
class App;
}

namespace reloc::dds {

namespace fdds = eprosima::fastdds::dds;

// Topic names (type names are the IDL's reloc::msg::*).
inline constexpr const char* kScanRequestTopic = "reloc/scan_request";
inline constexpr const char* kPoseReplyTopic = "reloc/pose_reply";
inline constexpr const char* kMotionHintTopic = "reloc/motion_hint";  // issue #16: tracking
inline constexpr const char* kTrackReplyTopic = "reloc/track_reply";
inline constexpr const char* kServerStatusTopic = "reloc/server_status";
inline constexpr const char* kTrainJobRequestTopic = "reloc/train_job_request";
inline constexpr const char* kTrainJobStatusTopic = "reloc/train_job_status";
inline constexpr const char* kTrainJobCancelTopic = "reloc/train_job_cancel";
inline constexpr const char* kModelReadyTopic = "reloc/model_ready";

// Writer/reader QoS profile names in the XML file.
inline constexpr const char* kRequestWriterQos = "request_writer";
inline constexpr const char* kRequestReaderQos = "request_reader";
inline constexpr const char* kReplyWriterQos = "reply_writer";
inline constexpr const char* kReplyReaderQos = "reply_reader";
inline constexpr const char* kStatusWriterQos = "status_writer";
inline constexpr const char* kStatusReaderQos = "status_reader";
inline constexpr const char* kEventWriterQos = "event_writer";
inline constexpr const char* kEventReaderQos = "event_reader";

class DdsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct DdsConfig {
  int domain = 0;
  std::string profile;  // "shm" | "udp"; empty: $RELOC_DDS_PROFILE, else "shm"
  std::string profiles_file;  // empty: $RELOC_DDS_PROFILES_FILE, else the shipped file
  SecurityConfig security;  // off unless a PKI dir is given (security.hpp)
};

// Adds --domain (default $RELOC_DOMAIN, else 0), --dds-profile, --dds-profiles-file and the
// security options to a CLI11 app. Every binary with DDS options parses them here.
void add_dds_options(CLI::App& app, DdsConfig& config);
// Fills the empty fields from the environment and defaults; throws DdsError on a bad profile
// name, a domain outside 0..232 or a missing profiles file.
DdsConfig resolve_dds_config(DdsConfig config);
// The shipped profiles file: next to the sources at build time, or ../share/reloc/ installed.
std::string default_profiles_file();

// One DomainParticipant with a default publisher and subscriber; deletes everything it made.
class Participant {
 public:
  Participant(const DdsConfig& config, const std::string& name);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  fdds::DomainParticipant* get() const { return participant_; }
  const DdsConfig& config() const { return config_; }

  // Registers the type (once) and creates/returns the topic.
  template <typename PubSubType>
  fdds::Topic* topic(const std::string& name) {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = topics_.find(name);
    if (it != topics_.end()) return it->second;
    fdds::TypeSupport type(new CheckedPubSubType<PubSubType>());  // bad samples dropped, never thrown
    return make_topic(name, type);
  }
  // A content-filtered view of `topic`; nullptr when the filter cannot be created (e.g. no type
  // object), so the caller can fall back to filtering in its reader.
  fdds::ContentFilteredTopic* filtered_topic(fdds::Topic* topic, const std::string& name, const std::string& expression,
                                             const std::vector<std::string>& params);
  // Throws DdsError naming the topic and QoS profile on failure.
  fdds::DataWriter* writer(fdds::Topic* topic, const std::string& qos_profile,
                           fdds::DataWriterListener* listener = nullptr,
                           const fdds::StatusMask& mask = fdds::StatusMask::all());
  fdds::DataReader* reader(fdds::TopicDescription* topic, const std::string& qos_profile,
                           fdds::DataReaderListener* listener = nullptr,
                           const fdds::StatusMask& mask = fdds::StatusMask::all());
  // Removes listeners and deletes entities now (call before the listeners' owners die).
  void shutdown();

 private:
  fdds::Topic* make_topic(const std::string& name, fdds::TypeSupport& type);

  DdsConfig config_;
  fdds::DomainParticipant* participant_ = nullptr;
  fdds::Publisher* publisher_ = nullptr;
  fdds::Subscriber* subscriber_ = nullptr;
  std::mutex mutex_;
  std::map<std::string, fdds::Topic*> topics_;
};

}  // namespace reloc::dds
