from setuptools import find_packages, setup

package_name = 'pwa_runtime'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='PWA hybrid-control maintainers',
    maintainer_email='maintainers@pwa-hybrid.org',
    description=(
        'The lockstep runtime every node of the graph uses: topic specs, protocol '
        'bookkeeping, parameter tables, spin loop, the generic stepper node, test helpers.'),
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            # EXECUTABLES (pwa_runtime) -- keep one per line, sorted
        ],
    },
)
