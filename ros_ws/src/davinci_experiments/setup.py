"""Install the davinci_experiments ament_python package."""

import os

from setuptools import find_packages, setup

package_name = 'davinci_experiments'


def config_files():
    """Return data_files entries installing config/ (recursively) under share/."""
    entries = []
    for directory, _, files in os.walk('config'):
        paths = [os.path.join(directory, f) for f in files if f.endswith(('.yaml', '.yml'))]
        if paths:
            entries.append((os.path.join('share', package_name, directory), paths))
    return entries


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ] + config_files(),
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='da Vinci simulator maintainers',
    maintainer_email='maintainers@davinci-sim.org',
    description='Recorder, offline closed loop and analysis for the da Vinci Xi simulator.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'recorder_node = davinci_experiments.recorder_node:main',
            'davinci-analyze = davinci_experiments.analyze_cli:main',
            'davinci-bag-recover = davinci_experiments.recover_cli:main',
        ],
    },
)
