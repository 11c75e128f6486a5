from setuptools import find_packages, setup

package_name = "acc_planner"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="ebooster maintainers",
    maintainer_email="maintainers@ebooster.dev",
    description="Full-speed-range ACC planner with stop and go, and an emergency brake source.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "acc_planner = acc_planner.acc_planner_node:main",
            "emergency_brake = acc_planner.emergency_brake_node:main",
        ],
    },
)
