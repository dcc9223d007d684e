from setuptools import find_packages, setup

PACKAGE = "urts_sim_bridge"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="URTS maintainers",
    maintainer_email="maintainers@urts.dev",
    description="pybullet world of quadrotors and 12-DOF bipeds, run in lockstep with /clock.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "sim_bridge = urts_sim_bridge.node:main",
        ],
    },
)
