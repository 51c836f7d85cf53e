from glob import glob

from setuptools import find_packages, setup

package_name = 'pwa_controller'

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
        'Integral-error, feed-forward and state-feedback control with the static dead-'
        'zone compensator and the control-value low-pass filter; gain design and '
        'stability analysis.'),
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            # EXECUTABLES (pwa_controller) -- keep one per line, sorted
            'controller = pwa_controller.node:main',
            'design = pwa_controller.design.cli:main',
        ],
    },
)
