schema: finhil.actuator/1
kind: external
bus: "udp://239.74.163.2:43120?iface=127.0.0.1"
capabilities: {tachometer: false, load_rig: false}
potentiometer: {range_min_deg: -30, range_max_deg: 30, rate_hz: 1000}
safety: {soft_limit_deg: 25}
