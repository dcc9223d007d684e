from setuptools import find_packages, setup

PACKAGE = "urts_motion"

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
    description=(
        "Local motion planning: UAV spline flight and biped LIPM/ZMP preview walking with IK "
        "(paper Sections II.D, III)."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "motion_planner = urts_motion.node:main",
        ],
    },
)
