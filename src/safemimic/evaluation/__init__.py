"""Evaluation (paper Sec. IV): binding parsed plans to tasks, the baselines, metrics and the benchmark."""
