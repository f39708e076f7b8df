# The paper's metrics against ground truth (issue 3 onwards).
tlsbim_stage(evaluation DEPS tlsbim::common tlsbim::processing tlsbim::simulators)
