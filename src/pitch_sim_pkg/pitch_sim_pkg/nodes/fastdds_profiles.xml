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

  And the participants' discovery announcements at start-up: 40 every 250 ms (the first 10 s)
  instead of Fast DDS' 5 every 100 ms, then every 3 s (its default). A process that misses the
  first exchange with a new one learns of it at the next announcement only, and the vehicle,
  waiting for its consumers to see its writers, started 3.1-3.2 s late (3 of 7 lockstep braking
  runs, 2026-12-22; with announcements every 250 ms all along, 0 of 9). Not every 250 ms all
  along: the participant's event thread sends each announcement to every peer over UDP, and a
  realtime vehicle's publication meanwhile waits ~0.4 ms on a lock that thread holds (the
  participant's send lock, by all appearances): a scheduler trace of held publications
  (bench/trace_sched.py, per miss, holds; 2026-12-24) put 20 of 23 publications held > 0.5 ms
  on a wait the vehicle's own event thread ended, 250 ms apart, the other processes' UDP
  receive threads running meanwhile. With this profile: 6, 13 and 6 such
  holds in three 60 s realtime rides against 19, 43 and 26 side by side with 250 ms all along;
  8 lockstep braking runs started 0.23-0.47 s after the vehicle was made (0.25-0.85 s before).
  Nothing else is set; every QoS policy is still the node's own (ROS QoS wins).
-->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <participant profile_name="pitch_sim_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <initialAnnouncements>
              <count>40</count>
              <period>
                <sec>0</sec>
                <nanosec>250000000</nanosec>
              </period>
            </initialAnnouncements>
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
