<?xml version="1.0" encoding="UTF-8" ?>
<!-- ReLoc DDS profiles for networks without multicast (the compose profile "discovery", or
     hosts on different subnets): the same transports and QoS as dds/profiles/reloc_profiles.xml
     (tests/deploy/check_deploy.py keeps them identical), but every participant is a DISCOVERY
     CLIENT of a Fast DDS discovery server (`fastdds discovery -i 0 -l 172.28.0.2 -p 11811`) instead
     of announcing itself by multicast. Select it with
       RELOC_DDS_PROFILES_FILE=/opt/reloc/share/reloc_discovery_profiles.xml
     The server address is 172.28.0.2:11811, the discovery container's fixed address on the compose
     network; for other set-ups scripts/deploy-hosts writes a copy with your address (an IPv4
     address: locators take no host names). -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>reloc_shm</transport_id>
        <type>SHM</type>
        <segment_size>16777216</segment_size>
        <port_queue_capacity>1024</port_queue_capacity>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>reloc_udp</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>reloc_udp_mtu</transport_id>
        <type>UDPv4</type>
        <!-- 1500-byte MTU less IP (20), UDP (8) and room for a tunnel's header. -->
        <maxMessageSize>1400</maxMessageSize>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="shm">
      <rtps>
        <name>reloc_shm</name>
        <builtin>
          <discovery_config>
            <!-- A client of the `fastdds discovery -i 0` server (prefix 44.53.00.5f...: server id 0). -->
            <discoveryProtocol>CLIENT</discoveryProtocol>
            <discoveryServersList>
              <RemoteServer prefix="44.53.00.5f.45.50.52.4f.53.49.4d.41">
                <metatrafficUnicastLocatorList>
                  <locator><udpv4><address>172.28.0.2</address><port>11811</port></udpv4></locator>
                </metatrafficUnicastLocatorList>
              </RemoteServer>
            </discoveryServersList>
          </discovery_config>
        </builtin>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>reloc_shm</transport_id>
          <transport_id>reloc_udp</transport_id>
        </userTransports>
      </rtps>
    </participant>

    <participant profile_name="udp">
      <rtps>
        <name>reloc_udp</name>
        <builtin>
          <discovery_config>
            <!-- A client of the `fastdds discovery -i 0` server (prefix 44.53.00.5f...: server id 0). -->
            <discoveryProtocol>CLIENT</discoveryProtocol>
            <discoveryServersList>
              <RemoteServer prefix="44.53.00.5f.45.50.52.4f.53.49.4d.41">
                <metatrafficUnicastLocatorList>
                  <locator><udpv4><address>172.28.0.2</address><port>11811</port></udpv4></locator>
                </metatrafficUnicastLocatorList>
              </RemoteServer>
            </discoveryServersList>
          </discovery_config>
        </builtin>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>reloc_udp</transport_id>
        </userTransports>
      </rtps>
    </participant>

    <participant profile_name="lossy">
      <rtps>
        <name>reloc_lossy</name>
        <builtin>
          <discovery_config>
            <!-- A client of the `fastdds discovery -i 0` server (prefix 44.53.00.5f...: server id 0). -->
            <discoveryProtocol>CLIENT</discoveryProtocol>
            <discoveryServersList>
              <RemoteServer prefix="44.53.00.5f.45.50.52.4f.53.49.4d.41">
                <metatrafficUnicastLocatorList>
                  <locator><udpv4><address>172.28.0.2</address><port>11811</port></udpv4></locator>
                </metatrafficUnicastLocatorList>
              </RemoteServer>
            </discoveryServersList>
          </discovery_config>
        </builtin>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>reloc_udp_mtu</transport_id>
        </userTransports>
      </rtps>
    </participant>

    <!-- Requests and replies: reliable, bounded per-robot history (instances are keyed by
         robot_id), realloc memory for the unbounded point sequence, synchronous publish
         (fragments fine and is faster than ASYNC in 2.9). -->
    <data_writer profile_name="request_writer">
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
      </qos>
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>32</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>512</max_samples><max_instances>16</max_instances>
          <max_samples_per_instance>32</max_samples_per_instance>
        </resourceLimitsQos>
      </topic>
      <!-- A sample or fragment lost on the wire is re-sent after the reader's NACK, which answers
           a heartbeat: every 0.1 s while a sample is unacknowledged, not Fast DDS's default 3 s
           (longer than a request's time-out). No heartbeats while everything is acknowledged. -->
      <times><heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod></times>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="request_reader">
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>65536</max_samples><max_instances>1024</max_instances>
          <max_samples_per_instance>64</max_samples_per_instance>
        </resourceLimitsQos>
      </topic>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <data_writer profile_name="reply_writer">
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
      </qos>
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>65536</max_samples><max_instances>1024</max_instances>
          <max_samples_per_instance>64</max_samples_per_instance>
        </resourceLimitsQos>
      </topic>
      <!-- A sample or fragment lost on the wire is re-sent after the reader's NACK, which answers
           a heartbeat: every 0.1 s while a sample is unacknowledged, not Fast DDS's default 3 s
           (longer than a request's time-out). No heartbeats while everything is acknowledged. -->
      <times><heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod></times>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="reply_reader">
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos>
      </topic>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <!-- ROS 2 front (server/src/ros2_front.hpp). PointCloud2 reader: best effort, so it matches
         both SensorDataQoS drivers (best effort, keep last 5, volatile) and reliable publishers;
         a burst beyond the queue is the native path's 'overloaded'. Pose and diagnostics writers:
         reliable, volatile, keep last, as ROS 2's default subscriptions (reliable, volatile)
         read them (a best-effort subscription matches a reliable writer too). -->
    <data_reader profile_name="ros2_points_reader">
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos></topic>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
    <!-- A robot's nav_msgs/Odometry (reloc_client live --odometry-topic): best effort and
         volatile so it matches any ROS 2 publisher; only the latest message matters. -->
    <data_reader profile_name="ros2_odometry_reader">
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
    <data_writer profile_name="ros2_pose_writer">
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>32</depth></historyQos></topic>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_writer profile_name="ros2_diagnostics_writer">
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos></topic>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>

    <!-- Heartbeat and events: a late joiner gets the latest sample per key at once. -->
    <data_writer profile_name="status_writer">
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="status_reader">
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <!-- Training jobs and model-ready events: reliable, the latest few per key kept for late
         joiners (a restarted server learns the newest model of each scene). -->
    <data_writer profile_name="event_writer">
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>4</depth></historyQos></topic>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="event_reader">
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>4</depth></historyQos></topic>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
  </profiles>
</dds>
