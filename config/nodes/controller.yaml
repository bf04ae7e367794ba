# finhil-controller node config (docs/nodes.md). Flags override these keys. SI units.
node_name: controller
# domain: 42
# partition: finhil
# dds_profile: config/dds/localhost.xml
# can_uri: socketcan:can0
once: false
status_period_s: 0.1
plan_wait_s: 5.0
realtime:
  fifo_priority: 0
  cpus: []
  lock_memory: false
  defaults: true            # real-time runs request SCHED_FIFO 80 + mlockall (refusals: status.json); false = only the above
controller:
  pot_source: counts        # counts: the card's ADC calibration (bit-exact with the in-process loop); angle: the frame's Pot_Angle
  lockstep_timeout_s: 5.0   # lockstep: no SYNC this long (wall clock) -> run error
  rt_trigger_timeout_s: 0.005  # real time: tick k's cycle starts on its sensor frames, at the latest this long after its deadline
  telemetry_batch: 100
  publish_period_s: 0.01
