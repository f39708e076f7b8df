# Structure pipeline and building model (issue 3).
tlsbim_stage(processing DEPS tlsbim::common)
