from glob import glob

from setuptools import find_packages, setup

package_name = 'pwa_plant'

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
        'Simulated hydraulic rig (servo valve, differential cylinder: full-order, reduced'
        ' and PWA models, environments, sensors) and the PWA systems core library the '
        'other packages import.'),
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            # EXECUTABLES (pwa_plant) -- keep one per line, sorted
            'hydraulic_plant = pwa_plant.node:main',
            'pwa = pwa_plant.pwa.cli:main',
            'pwa_model_plant = pwa_plant.model_node:main',
        ],
    },
)
