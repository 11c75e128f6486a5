from setuptools import find_packages, setup

package_name = "ebooster_control"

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
    description="Inverse brake model and cascaded pressure-position controller.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "inverse_model = ebooster_control.inverse_model_node:main",
            "pressure_controller = ebooster_control.pressure_controller_node:main",
        ],
    },
)
