from glob import glob

from setuptools import find_packages, setup

package_name = 'pwa_bringup'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/layouts', glob('layouts/*.xml') + glob('layouts/*.json')),
        ('share/' + package_name + '/rosbag2', glob('rosbag2/*.yaml')),
        ('share/' + package_name + '/graphs', glob('graphs/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
    ],
    package_data={package_name: ['data/*.yaml', 'data/*.json']},
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='PWA hybrid-control maintainers',
    maintainer_email='maintainers@pwa-hybrid.org',
    description=(
        'Scenario launcher, rosbag2 recorder, bag playback and analysis, the reproduce '
        'command and the scenario parameter files.'),
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            # EXECUTABLES (pwa_bringup) -- keep one per line, sorted
            'analyze = pwa_bringup.analyze:main',
            'container = pwa_bringup.container:main',
            'recorder = pwa_bringup.recorder:main',
            'replay = pwa_bringup.replay:main',
            'reproduce = pwa_bringup.reproduce:main',
            'scenario = pwa_bringup.launcher:main',
        ],
    },
)
