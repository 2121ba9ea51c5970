"""The runtime layer, the project's controller_manager: the in-process engine that runs the
control laws and the supervisors in closed loop, as the launcher does on the graph, and the
offline trainers built on it (arm_train_dnn, arm_train_classifier, arm_fix_thresholds, train_vsc)."""
