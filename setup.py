"""ament_python package setup; console scripts install into lib/affordance_predictor (setup.cfg)."""

from glob import glob

from setuptools import Extension, find_packages, setup

PACKAGE = "affordance_predictor"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    package_data={PACKAGE: ["resources/*.urdf", "resources/*.yaml", "resources/*.json", "resources/*.xml",
                            "resources/weights/*.pt", "resources/weights/*.json"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/launch", glob("launch/*.py")),
        (f"share/{PACKAGE}/config", glob("config/*.yaml") + glob("config/*.rviz")),
        (f"share/{PACKAGE}/resources", glob(f"{PACKAGE}/resources/*.urdf") + glob(f"{PACKAGE}/resources/*.yaml")),
    ],
    # Plain-pip dependencies; the ROS 2 Python wheels come from requirements.txt (or the ROS
    # installation) and are declared in package.xml.
    install_requires=["numpy", "pyyaml", "h5py", "tqdm", "matplotlib", "torch>=2.13,<2.15",
                      "pin", "mcap", "mcap-ros2-support", "rosbags"],
    # The goal solver's C loops (called through ctypes; the package runs without them, slower).
    ext_modules=[Extension(f"{PACKAGE}.motion._kernels", [f"{PACKAGE}/motion/_kernels.c"],
                           depends=[f"{PACKAGE}/motion/_kernels_passes.h"],
                           extra_compile_args=["-O3", "-fno-math-errno", "-ffp-contract=fast", "-std=c11"], optional=True)],
    zip_safe=False,
    maintainer="affordance_predictor maintainers",
    maintainer_email="maintainers@affordance-predictor.dev",
    description="Affordance-conditioned full-body motion prediction for ROS 2",
    license="BSD-3-Clause",
    python_requires=">=3.10",
    entry_points={
        "console_scripts": [
            "affordance-predictor = affordance_predictor.cli.main:main",
            "place_node = affordance_predictor.ros.place_node:main",
            "grasp_node = affordance_predictor.ros.grasp_node:main",
            "predictor_node = affordance_predictor.ros.predictor_node:main",
            "affordance_suite = affordance_predictor.ros.suite:main",
            "replay = affordance_predictor.ros.replay:main",
            "evaluate = affordance_predictor.evaluation.cli:main",
        ],
    },
)
