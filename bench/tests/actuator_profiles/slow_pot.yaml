schema: finhil.actuator/1
kind: external
bus: "socketcan:can1"
capabilities: {tachometer: true, load_rig: true}
potentiometer: {range_min_deg: -35, range_max_deg: 35, rate_hz: 500}
safety: {sensor_timeout_s: 0.05}
