# finhil-plant node config (docs/nodes.md). Flags override these keys. SI units.
node_name: plant            # NodeStatus key
# domain: 42                # DDS domain (default: env FINHIL_DDS_DOMAIN, else 42)
# partition: finhil         # DDS partition = run group
# dds_profile: config/dds/localhost.xml   # default; config/dds/lan.xml for a real network
# can_uri: socketcan:can0   # override the plan's can_uri (e.g. the actuator side of a real bus)
once: false                 # serve runs until SIGINT/SIGTERM
status_period_s: 0.1        # NodeStatus period (<= 0.5 s: the topic's offered deadline)
plan_wait_s: 5.0            # ARM received before its plan: wait this long
realtime:
  fifo_priority: 0          # 1..99: SCHED_FIFO for the cycle (warning + fallback when not permitted)
  cpus: []                  # pin the cycle thread, e.g. [1]
  lock_memory: false        # mlockall during real-time runs
  defaults: true            # real-time runs request SCHED_FIFO 80 + mlockall (refusals: status.json); false = only the above
safety:
  watchdog_s: 0.02          # no valid amplifier frame this long -> amplifier off + fault frame (plan's watchdog_s wins if > 0)
  over_current_A: 60.0      # |i_a| above this -> safe state (latched for the run)
plant:
  lockstep_timeout_factor: 50   # lockstep: wall-clock wait for the amplifier frame = factor x watchdog_s
  truth_batch: 100          # TruthSamples per TruthBatch
  publish_period_s: 0.01    # DDS hand-off drain period
  start_lead_s: 0.0         # real time: extra delay after the START time
  rt_answer_window_s: 0.0008  # real time: wait this long after tick k's sensor frames for AMP_CMD(k), applied at its arrival
