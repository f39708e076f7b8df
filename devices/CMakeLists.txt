# Device drivers (CAN robot base, RFID reader, TLS unit) arrive with issue 5; until then the
# target only declares its place in the dependency graph.
tlsbim_stage(devices DEPS tlsbim::common)
