<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS (rmw_fastrtps_cpp) defaults for the graph's processes: leo_dynamics.nodes
     use_fastdds_profiles() points FASTRTPS_DEFAULT_PROFILES_FILE here unless the user has
     set it. Only timings are changed; the transports, QoS policies and discovery range
     stay rmw_fastrtps's (ROS_AUTOMATIC_DISCOVERY_RANGE).
     Seen on a 2-core machine in multi-process runs (one node per process; docs/graph.md,
     "Fast DDS timings"): with Fast DDS's defaults a 5-day run stalled four times for
     2.5-3 s, and the start waited about 3 s for discovery in three runs of four. The
     speed with these values: benchmarks/results/processes.json. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="leo_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <!-- Announce 20 times 0.1 s apart after start-up, then every 0.5 s (defaults 5
               times 0.1 s, then 3 s): a node process that starts while another's
               announcements are over finds it within 0.5 s instead of 3 s. -->
          <initialAnnouncements>
            <count>20</count>
            <period><sec>0</sec><nanosec>100000000</nanosec></period>
          </initialAnnouncements>
          <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <!-- A reliable writer resends a sample its reader missed (lost in transport in a burst)
       only after its next heartbeat: every 20 ms instead of 3 s. -->
  <data_writer profile_name="leo_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>20000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
  <!-- The reader answers a heartbeat at once (default 5 ms later). Its history has no
       sample limit (0: unlimited; Fast DDS's default is 5000 samples, which rmw_fastrtps
       keeps for KEEP_ALL): a burst of more than 5000 messages on one topic before the
       executor takes any (a lagging science worker's outputs, published when they come
       back) lost every sample past the 5000th in one process, silently, with no resend;
       between processes the writer resends them only at its next heartbeat. KEEP_ALL keeps
       all; tested in leo_bringup/test/test_fastdds_profiles.py. -->
  <data_reader profile_name="leo_reader" is_default_profile="true">
    <topic>
      <resourceLimitsQos>
        <max_samples>0</max_samples>
        <max_instances>0</max_instances>
        <max_samples_per_instance>0</max_samples_per_instance>
      </resourceLimitsQos>
    </topic>
    <times>
      <heartbeatResponseDelay><sec>0</sec><nanosec>0</nanosec></heartbeatResponseDelay>
    </times>
  </data_reader>
</profiles>
