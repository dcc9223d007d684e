from setuptools import find_packages, setup

PACKAGE = "urts_common"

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
        "Shared URTS helpers: topic names, QoS, msg<->numpy conversions, frames, robot models and the scenario schema."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [],
    },
)
