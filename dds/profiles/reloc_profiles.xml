<?xml version="1.0" encoding="UTF-8" ?>
<!-- ReLoc DDS QoS and transports (Fast DDS 2.9). Pick the participant profile with
     RELOC_DDS_PROFILE=shm|udp|lossy or --dds-profile; RELOC_DDS_PROFILES_FILE overrides this file.
     shm: explicit shared memory with a 16 MiB segment (500 KB..2 MB scans travel without the
          buffer-invalidated repairs a 0.5 MiB default segment gives) + UDPv4 for remote peers,
          built-in transports off.
     udp: UDPv4 only (containers without ipc: host, remote links) with 4 MiB socket buffers:
          default buffers drop fragments of 400 KB samples and NACK repair costs ~20 ms.
     lossy: UDPv4 in datagrams under a 1500-byte link MTU (WiFi, cellular, a VPN): the kernel no
          longer splits a 64 KB datagram into ~45 IP fragments, of which one lost one loses all;
          DDS fragments the sample and repairs only the lost pieces (reliability_netem_test).
     Both: participants announce themselves every 0.5 s (default 3 s). A server restarted after
     SIGKILL reuses the dead one's SHM port, so a peer's direct reply to its first announcement
     is lost and it meets its clients only at their next periodic announcement (0.2 s -> 2.9 s
     resume in reliability_fault_test with 3 s); the 10 s lease also drops a dead peer sooner. -->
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
            <leaseDuration><sec>10</sec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>reloc_shm</transport_id>
          <transport_id>reloc_udp</transport_id>
        </userTransports>
      </rtps>
    </participant>

    <participant profile_name="lossy">
      <rtps>
        <name>reloc_lossy</name>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>10</sec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>reloc_udp_mtu</transport_id>
        </userTransports>
      </rtps>
    </participant>

    <participant profile_name="udp">
      <rtps>
        <name>reloc_udp</name>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>10</sec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>reloc_udp</transport_id>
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
