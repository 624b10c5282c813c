<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of every pitch_sim process (nodes/runner.py: use_project_dds_profile), used
  unless FASTDDS_DEFAULT_PROFILES_FILE (or FASTRTPS_DEFAULT_PROFILES_FILE) names another file.

  Why: a reliable writer repairs a sample its reader lost in transport (a starved reader's
  shared-memory port queue overflows in a lockstep burst) only after the reader hears of it, from
  a heartbeat piggybacked on the next sample or from the periodic heartbeat, 3 s by default. A
  lockstep vehicle that lost the last sample of a burst waits for the consumer's progress and
  publishes nothing, so it waited those 3 s: measured, 2 lockstep braking runs of 10 at 4.4-4.6x
  instead of 7-10x, and 0 of 10 with this profile (docs/NODES.md, "Flow control"). A heartbeat
  is a few bytes per writer and reader: 20 a second costs nothing measurable.
  Only the heartbeat period is set; every QoS policy is still the node's own (ROS QoS wins).
-->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <data_writer profile_name="pitch_sim_writer" is_default_profile="true">
      <times>
        <heartbeat_period>
          <sec>0</sec>
          <nanosec>50000000</nanosec>
        </heartbeat_period>
      </times>
    </data_writer>
  </profiles>
</dds>
