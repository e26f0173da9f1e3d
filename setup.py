"""ament_python setup for stewart_dynamics."""

from glob import glob
import os

from setuptools import find_packages, setup

package_name = 'stewart_dynamics'


def _bag_data_files(root='bags'):
    """
    Every file under bags/ (recursively) -> share/<pkg>/bags/<subdir>.

    Globbed at build time; yields nothing if bags/ is empty or missing.
    """
    # Paths are relative to the setup.py directory (setuptools' cwd), like
    # the config glob below.
    entries = []
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames.sort()
        files = sorted(os.path.join(dirpath, f) for f in filenames if f != '.gitkeep')
        if not files:
            continue
        # dirpath is 'bags' or 'bags/<subdir>...'
        entries.append((os.path.join('share', package_name, dirpath), files))
    return entries


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', sorted(glob('config/*.yaml'))),
        ('share/' + package_name + '/launch', sorted(glob('launch/*.launch.py'))),
        ('share/' + package_name + '/rviz', sorted(glob('rviz/*.rviz'))),
    ]
    + _bag_data_files(),
    install_requires=['setuptools', 'numpy', 'pyyaml'],
    zip_safe=True,
    maintainer='stewart_dynamics maintainers',
    maintainer_email='maintainer@example.com',
    description=(
        'Inverse dynamic model feedforward for a Gough-Stewart '
        'platform (after Fried, Djouani, Borojeni, Iqbal)'
    ),
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'feedforward_node = stewart_dynamics.node.node:main',
            'feedforward_lifecycle_node = stewart_dynamics.node.lifecycle_node:main',
            'stewart-dynamics = stewart_dynamics.cli:main',
            'stewart_sim_node = stewart_dynamics.node.sim_node:main',
        ],
    },
)
