<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS profile of the lock-step player (ros/lockstep.py): its reliable writers send a
     heartbeat every 2 ms, so that Publisher.wait_for_all_acked returns within milliseconds
     (with the default 3 s heartbeat period a wait can take 3 s). Loaded only by the player. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <publisher profile_name="affordance_lockstep_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>2000000</nanosec></heartbeatPeriod>
    </times>
  </publisher>
</profiles>
