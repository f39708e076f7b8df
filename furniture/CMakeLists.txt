# Furniture recognition and pose refinement.
tlsbim_stage(furniture DEPS tlsbim::common tlsbim::processing tlsbim::registration tlsbim::fmdb)
