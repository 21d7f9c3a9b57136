from glob import glob

from setuptools import find_packages, setup

package_name = 'leo_dynamics'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    # Fast DDS profiles the nodes point FASTRTPS_DEFAULT_PROFILES_FILE at.
    package_data={'leo_dynamics.nodes': ['fastdds_profiles.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Leonardo-BRDF simulator developers',
    maintainer_email='dev@leo-brdf.invalid',
    description=('Astrodynamics library (elements, J2+ force models, propagation, formation '
                 'design) and the propagator node.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'propagator = leo_dynamics.nodes.propagator:main',
        ],
    },
)
