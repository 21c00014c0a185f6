#include "reloc/dds/participant.hpp"

#include <CLI/CLI.hpp>
#include <Localization.h>
#include <LocalizationTypeObject.h>
#include <Training.h>
#include <TrainingTypeObject.h>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <spdlog/spdlog.h>

#include <cstdlib>
#include <filesystem>
#include <set>
#include <unistd.h>

namespace reloc::dds {

namespace fs = std::filesystem;
using eprosima::fastrtps::types::ReturnCode_t;

void add_dds_options(CLI::App& app, DdsConfig& config) {
  // RELOC_DOMAIN is the default (read by CLI11 when --domain is absent, with the same range
  // check), so a deployment sets the domain once for every binary.
  app.add_option("--domain", config.domain, "DDS domain id (0..232); default $RELOC_DOMAIN or 0")
      ->envname("RELOC_DOMAIN")
      ->check(CLI::Range(0, 232))
      ->capture_default_str();
  app.add_option("--dds-profile", config.profile,
                 "DDS transport profile: shm (shared memory + UDPv4), udp (UDPv4 only) or lossy (UDPv4 in "
                 "datagrams under the link MTU, for WiFi and other lossy links); "
                 "default $RELOC_DDS_PROFILE or shm");
  app.add_option("--dds-profiles-file", config.profiles_file,
                 "Fast DDS XML profiles file; default $RELOC_DDS_PROFILES_FILE or the shipped one");
  add_security_options(app, config.security);
}

std::string default_profiles_file() {
  std::vector<std::string> candidates;
#ifdef RELOC_DDS_DEFAULT_PROFILES
  candidates.push_back(RELOC_DDS_DEFAULT_PROFILES);
#endif
  // Installed layout: <prefix>/bin/exe -> <prefix>/share/reloc/reloc_profiles.xml
  std::error_code ec;
  fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) candidates.push_back((exe.parent_path().parent_path() / "share/reloc/reloc_profiles.xml").string());
  for (const auto& c : candidates)
    if (fs::is_regular_file(c, ec)) return c;
  return candidates.empty() ? std::string() : candidates.front();
}

DdsConfig resolve_dds_config(DdsConfig config) {
  if (config.profile.empty()) {
    const char* env = std::getenv("RELOC_DDS_PROFILE");
    config.profile = (env && *env) ? env : "shm";
  }
  if (config.profile != "shm" && config.profile != "udp" && config.profile != "lossy")
    throw DdsError("unknown DDS profile '" + config.profile + "' (known: shm, udp, lossy)");
  if (config.profiles_file.empty()) {
    const char* env = std::getenv("RELOC_DDS_PROFILES_FILE");
    config.profiles_file = (env && *env) ? env : default_profiles_file();
  }
  std::error_code ec;
  if (!fs::is_regular_file(config.profiles_file, ec))
    throw DdsError("DDS profiles file not found: '" + config.profiles_file +
                   "' (set RELOC_DDS_PROFILES_FILE or --dds-profiles-file)");
  // 232 is the highest domain whose RTPS ports stay below 65536 with the default port mapping.
  if (config.domain < 0 || config.domain > 232)
    throw DdsError("DDS domain " + std::to_string(config.domain) + " out of range 0..232");
  return config;
}

namespace {

std::mutex g_factory_mutex;

// Fast DDS rejects a second load of the same profile names, so load each file once per process.
void load_profiles_once(const std::string& path) {
  static std::set<std::string> loaded;
  std::lock_guard<std::mutex> lock(g_factory_mutex);
  std::string key = fs::weakly_canonical(path).string();
  if (loaded.count(key)) return;
  static bool types_registered = false;
  if (!types_registered) {
    // Type objects let content filters on robot_id parse field names.
    ::registerLocalizationTypes();
    ::registerTrainingTypes();
    types_registered = true;
  }
  auto rc = fdds::DomainParticipantFactory::get_instance()->load_XML_profiles_file(path);
  if (rc != ReturnCode_t::RETCODE_OK)
    throw DdsError("cannot load DDS profiles from '" + path + "' (XML error; see Fast DDS log)");
  loaded.insert(key);
}

}  // namespace

Participant::Participant(const DdsConfig& cfg, const std::string& name) : config_(resolve_dds_config(cfg)) {
  load_profiles_once(config_.profiles_file);
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos qos;
  if (factory->get_participant_qos_from_profile(config_.profile, qos) != ReturnCode_t::RETCODE_OK)
    throw DdsError("DDS profile '" + config_.profile + "' not in " + config_.profiles_file);
  qos.name(name + "@" + std::to_string(::getpid()));
  const SecurityConfig sec = resolve_security_config(config_.security, name);
  apply_security(qos, sec);
  // Running without DDS Security is an explicit choice (no PKI given): say so, once per process.
  static std::once_flag insecure_warned;
  if (!enabled(sec))
    std::call_once(insecure_warned, [] {
      spdlog::warn(
          "DDS Security off (no --security-dir / RELOC_SECURITY_DIR): every participant on the domain can read the "
          "poses and send requests; scripts/make-pki makes a fleet PKI");
    });
  participant_ = factory->create_participant(static_cast<fdds::DomainId_t>(config_.domain), qos);
  if (!participant_)
    throw DdsError("cannot create DDS participant (domain " + std::to_string(config_.domain) + ", profile " +
                   config_.profile + ")" +
                   (enabled(sec) ? "; DDS Security identity '" + sec.identity +
                                       "': check its certificate and permissions, RELOC_DDS_VERBOSE=1 "
                                       "shows Fast DDS's reason"
                                 : ""));
  publisher_ = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  subscriber_ = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (!publisher_ || !subscriber_) {
    shutdown();
    throw DdsError("cannot create DDS publisher/subscriber");
  }
  spdlog::debug("DDS participant '{}' domain {} profile {} ({})", name, config_.domain, config_.profile,
                config_.profiles_file);
}

Participant::~Participant() { shutdown(); }

void Participant::shutdown() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!participant_) return;
  // Listeners first, so no callback runs into an owner that is being destroyed.
  std::vector<fdds::DataReader*> readers;
  if (subscriber_) subscriber_->get_datareaders(readers);
  for (auto* r : readers) r->set_listener(nullptr);
  participant_->delete_contained_entities();
  fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  participant_ = nullptr;
  publisher_ = nullptr;
  subscriber_ = nullptr;
  topics_.clear();
}

fdds::Topic* Participant::make_topic(const std::string& name, fdds::TypeSupport& type) {
  // Type objects stay in this process (the content filter on robot_id reads them here) and off
  // the wire: Fast DDS 2.9.1's discovery server segfaults building a dynamic type from the
  // TypeObject of our sequence members (TypeObjectFactory::get_sequence_identifier).
  type->auto_fill_type_object(false);
  type->auto_fill_type_information(false);
  if (type.register_type(participant_) != ReturnCode_t::RETCODE_OK &&
      !participant_->find_type(type.get_type_name()).get())
    throw DdsError("cannot register DDS type " + type.get_type_name());
  auto* t = participant_->create_topic(name, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  if (!t) throw DdsError("cannot create DDS topic " + name);
  topics_[name] = t;
  return t;
}

fdds::ContentFilteredTopic* Participant::filtered_topic(fdds::Topic* topic, const std::string& name,
                                                        const std::string& expression,
                                                        const std::vector<std::string>& params) {
  std::lock_guard<std::mutex> lock(mutex_);
  return participant_->create_contentfilteredtopic(name, topic, expression, params);
}

fdds::DataWriter* Participant::writer(fdds::Topic* topic, const std::string& qos_profile,
                                      fdds::DataWriterListener* listener, const fdds::StatusMask& mask) {
  auto* w = publisher_->create_datawriter_with_profile(topic, qos_profile, listener, mask);
  if (!w) throw DdsError("cannot create DDS writer on " + topic->get_name() + " with QoS profile " + qos_profile);
  return w;
}

fdds::DataReader* Participant::reader(fdds::TopicDescription* topic, const std::string& qos_profile,
                                      fdds::DataReaderListener* listener, const fdds::StatusMask& mask) {
  auto* r = subscriber_->create_datareader_with_profile(topic, qos_profile, listener, mask);
  if (!r) throw DdsError("cannot create DDS reader on " + topic->get_name() + " with QoS profile " + qos_profile);
  return r;
}

}  // namespace reloc::dds
