from glob import glob

from setuptools import find_packages, setup

package_name = 'diode_circuit'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    package_data={package_name: ['data/*.yaml', 'data/*.json']},
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='PWA hybrid-control maintainers',
    maintainer_email='maintainers@pwa-hybrid.org',
    description=(
        'Tunnel-diode circuit rig of Papers A and B: circuit models, identification, open'
        ' and closed loop, PWA verification, rig node.'),
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            # EXECUTABLES (diode_circuit) -- keep one per line, sorted
            'diode_rig = diode_circuit.node:main',
        ],
    },
)
