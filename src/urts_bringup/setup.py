from setuptools import find_packages, setup

PACKAGE = "urts_bringup"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE, ["scenarios/default.yaml", "scenarios/short.yaml", "scenarios/paper.yaml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="URTS maintainers",
    maintainer_email="maintainers@urts.dev",
    description="The URTS launcher: validates a scenario and starts every node as its own process.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "urts_launch = urts_bringup.launcher:main",
        ],
    },
)
