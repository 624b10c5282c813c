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

  And the participants' discovery announcement, every 250 ms instead of 3 s: a process that
  misses the first exchange with a new one (it happens: 3 of 7 lockstep braking runs here,
  2026-12-22) learns of it at the next announcement only, and the vehicle, waiting for its
  consumers to see its writers, started 3.1-3.2 s late; with 250 ms, 0 of 9 (start wait 0.26-0.6
  s). An announcement is one small datagram per peer.
  Nothing else is set; every QoS policy is still the node's own (ROS QoS wins).
-->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <participant profile_name="pitch_sim_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>250000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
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
