from setuptools import find_packages, setup

PACKAGE = "urts_behavior"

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
    description="Behavior layer finite-state machine (paper Section II.C, Fig. 2).",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "behavior = urts_behavior.node:main",
        ],
    },
)
