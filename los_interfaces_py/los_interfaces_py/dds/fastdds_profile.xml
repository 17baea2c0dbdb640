<?xml version="1.0" encoding="UTF-8" ?>
<!-- The project's Fast DDS defaults (los_interfaces_py/dds_profile.py puts this file in
     FASTRTPS_DEFAULT_PROFILES_FILE for every process of the project, unless the user set one).
     It changes one thing: a reliable writer with samples not yet acknowledged sends a heartbeat
     every 0.1 s instead of Fast DDS's 3 s, so its readers acknowledge (and ask for what they
     missed) within 0.1 s. Everything else is Fast DDS's default; the ROS QoS of each
     topic still comes from the code (RMW_FASTRTPS_USE_QOS_FROM_XML is not set). -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <data_writer profile_name="los_default_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>100000000</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
