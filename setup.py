"""Packaging for puma_fuzzy_ctc (ament_python)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'puma_fuzzy_ctc'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml')),
        ('share/' + PACKAGE + '/config/rules', glob('config/rules/*.yaml')),
        ('share/' + PACKAGE + '/config/foxglove', glob('config/foxglove/*.json')),
        ('share/' + PACKAGE + '/launch', glob('launch/*.launch.py')),
        ('share/' + PACKAGE + '/urdf', glob('urdf/*.urdf')),
    ],
    # Runtime requirements live in requirements.txt so that a machine with a
    # system ROS 2 install does not get a second rclpy from pip.
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='puma_fuzzy_ctc maintainers',
    maintainer_email='maintainers@puma-fuzzy-ctc.invalid',
    description='Fuzzy computed-torque control of a PUMA-560 (ROS 2 Jazzy).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'puma-fuzzy-ctc = puma_fuzzy_ctc.cli:main',
            'plant = puma_fuzzy_ctc.nodes.plant:main',
            'controller = puma_fuzzy_ctc.nodes.controller:main',
            'reference = puma_fuzzy_ctc.nodes.reference:main',
            'recorder = puma_fuzzy_ctc.nodes.recorder:main',
            'foxglove_view = puma_fuzzy_ctc.nodes.foxglove_view:main',
        ],
    },
)
