"""Neural networks of the control layer: the static MLP of Chapter 3 and its training."""
