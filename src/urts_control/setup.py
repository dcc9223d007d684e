from setuptools import find_packages, setup

PACKAGE = "urts_control"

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
        "H-infinity observer-based feedback-linearization PID fault-tolerant tracking control (paper Section IV)."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "controller = urts_control.node:main",
        ],
    },
)
