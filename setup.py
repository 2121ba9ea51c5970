"""ament_python package nn_arm_control: installs with pip into a venv or with colcon in a ROS 2 workspace."""
from glob import glob

from setuptools import setup

PACKAGE = "nn_arm_control"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=["arm_interfaces", "arm_networks", "stanford_arm_sim", "nn_controllers", "rule_supervisor",
              "arm_runtime", "arm_graph", "arm_studies", "arm_studies.common",
              "arm_studies.chapter4", "arm_studies.chapter4_arm", "arm_studies.composite", "arm_studies.mapping", "arm_studies.chapter5",
              "arm_studies.chapter3"],
    package_data={
        "stanford_arm_sim": ["scenarios/*.yaml"],
        "nn_controllers": ["config/*.yaml", "config/*.json"],
        "rule_supervisor": ["config/*.yaml", "config/*.json"],
        "arm_graph": ["nodes_doc_notes/*.md"],
        "arm_studies.chapter4": ["*.j2", "*.md"],
        "arm_studies.chapter4_arm": ["*.j2", "*.md"],
        "arm_studies.composite": ["*.j2", "*.md"],
        "arm_studies.mapping": ["*.j2", "*.md"],
        "arm_studies.chapter5": ["*.j2", "*.md"],
        "arm_studies.chapter3": ["*.j2", "*.md"],
    },
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("nn_controllers/config/*.yaml")),
        (f"share/{PACKAGE}/scenarios", glob("stanford_arm_sim/scenarios/*.yaml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
        (f"share/{PACKAGE}/urdf", ["urdf/stanford_arm.urdf"]),
        (f"share/{PACKAGE}/foxglove", ["foxglove/nn_arm_control.json"]),
        (f"share/{PACKAGE}/plotjuggler", ["plotjuggler/nn_arm_control.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="nn_arm_control maintainers",
    maintainer_email="maintainers@nn-arm-control.invalid",
    description="Neural-network-based adaptive control of the Stanford arm as a ROS 2 node graph",
    license="Apache-2.0",
    extras_require={"test": ["pytest"]},
    entry_points={
        "console_scripts": [
            "arm_sim = stanford_arm_sim.sim_node:main",
            "joint_controller = nn_controllers.controller_node:main",
            "bag_recorder = arm_graph.recorder_node:main",
            "arm_launch = arm_graph.launcher:main",
            "arm_experiment = arm_graph.experiment:main",
            "arm_sweep = arm_graph.sweep:main",
            "arm_bag_repair = arm_graph.bag_repair:main",
            "arm_bag_play = arm_graph.bag_play_node:main",
            "arm_bag_report = arm_graph.bag_report:main",
            "arm_bag_info = arm_graph.bag_info:main",
            "supervisor = rule_supervisor.supervisor_node:main",
            "arm_train_classifier = arm_runtime.train_classifier:main",
            "arm_train_dnn = arm_runtime.train_dnn:main",
            "arm_fix_thresholds = arm_runtime.thresholds:main",
        ],
    },
)
