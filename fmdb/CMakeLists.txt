# Facilities-management database.
tlsbim_stage(fmdb DEPS tlsbim::common)
