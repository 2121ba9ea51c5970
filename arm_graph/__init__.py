"""Orchestration: what starts, records and measures the graph - the launcher, the in-process
experiment runner, the recorder and bag tools, bag analysis, plots and the benchmark."""
