from setuptools import find_packages, setup

PACKAGE = "urts_planning"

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
    description="Ground-station task allocation and per-agent OMPL path planning (paper Sections II.A-II.B).",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "task_allocator = urts_planning.task_allocator_node:main",
            "path_planner = urts_planning.path_planner_node:main",
        ],
    },
)
