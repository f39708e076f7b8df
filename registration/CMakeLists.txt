# Scan registration (issue 4).
tlsbim_stage(registration DEPS tlsbim::common)
