from setuptools import find_packages, setup

package_name = "ebooster_common"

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
    description="Shared parameter specs, scenarios and node helpers of the ebooster packages.",
    license="Apache-2.0",
)
