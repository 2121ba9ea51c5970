"""Decision units that pick each joint's MRAC variant (rule base, NN classifier): see issue 4."""
