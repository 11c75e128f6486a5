from setuptools import find_packages, setup

package_name = "ebooster_tools"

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
    description="Recorder, command player and bag analysis of the ebooster graph.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "recorder = ebooster_tools.recorder:main",
            "command_player = ebooster_tools.command_player:main",
            "analyse = ebooster_tools.analyse:main",
        ],
    },
)
