from setuptools import find_packages, setup

package_name = "ebooster_plant"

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
    description="Simulated electronic brake booster, HCU, vehicle and world.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "plant = ebooster_plant.plant_node:main",
        ],
    },
)
