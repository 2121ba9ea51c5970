"""The node graph's shared plumbing: topic names and QoS, launcher, bag recorder."""
