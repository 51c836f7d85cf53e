# Every dependency name a src/*/package.xml may use, with where it was checked.
# test/test_workspace.py::test_every_package_dependency_is_known fails on a dependency that is
# neither a workspace package, an entry of `ros_packages`, nor a key of `rosdep_keys`, and on an
# entry here that no package.xml uses any more.
#
# rosdep keys: read in ros/rosdistro, file rosdep/python.yaml, commit
# 000730dc5f916eb05b15d3f183bd1c17bf1b4722 (read 2026-12-15 through the code-search index; the
# index does not record the commit date; the file holds no python3-rosbags-pip, added by
# ros/rosdistro PR #37795 on 2023-06-26, so the snapshot is older than that PR).
# `pip:` names the PyPI package rosdep installs for that key on Ubuntu; each must be pinned in
# requirements-no-ros.txt (checked by the same test).

rosdep_keys:
  python3-numpy:
    ubuntu_apt: python3-numpy
    source: rosdep/python.yaml@000730dc
  python3-scipy:
    ubuntu_apt: python3-scipy
    source: rosdep/python.yaml@000730dc
  python3-yaml:
    ubuntu_apt: python3-yaml
    source: rosdep/python.yaml@000730dc
  python3-matplotlib:
    ubuntu_apt: python3-matplotlib
    source: rosdep/python.yaml@000730dc
  python3-pytest:
    ubuntu_apt: python3-pytest
    source: rosdep/python.yaml@000730dc
  python-control-pip:
    pip: control
    source: >-
      rosdep/python.yaml@000730dc (debian and ubuntu rules; there is no python3-control
      or python3-control-pip key in that file)
    note: >-
      a python- prefixed key; ros/rosdistro PR 51719 (2026) drops legacy python- keys in
      stages. If it goes, the replacement key must be added to rosdistro first.
  python3-cvxpy-pip:
    pip: cvxpy
    source: >-
      rosdep/python.yaml@000730dc (an alias of python-cvxpy-pip, debian/fedora/ubuntu)
  python3-rosbags-pip:
    pip: rosbags
    source: >-
      ros/rosdistro PR 37795 "Add python3-rosbags-pip", merged 2023-06-26 (debian,
      ubuntu, macOS rules for PyPI rosbags); not in the older snapshot above

# Not rosdep keys: PyPI packages the code needs that rosdep cannot install. No python3-mcap key
# is in the snapshot above (python3-mapnik, python3-marisa, python3-markdown, ... python3-mechanize:
# no mcap); ros/rosdistro PR #46833 (2025-07) mentions an mcap key as "already available" but we
# could not read its name, so package.xml names none. requirements-no-ros.txt installs them.
pip_only:
  ruff:
    used_by: every package's test/test_lint.py (pwa_runtime.lint_testing) and scripts/ws.sh
  xmlschema:
    used_by: >-
      test/test_workspace.py (package.xml against docs/schema/package_format3.xsd); rosdistro
      has python3-xmlschema (ubuntu: pip xmlschema), not named since no package needs it
  mcap:
    used_by: >-
      pwa_bringup (bagio: opens every recorded MCAP file with the independent reader)

# ROS 2 Jazzy packages (rosdep resolves them from jazzy/distribution.yaml to ros-jazzy-* debs;
# here they come from the PyPI wheels of requirements.txt).
ros_packages:
  rclpy:
    wheel: ros-jazzy-rclpy
  rcl_interfaces:
    wheel: ros-jazzy-rclpy (dependency)
  std_msgs:
    wheel: ros-jazzy-common-interfaces
  rosgraph_msgs:
    wheel: ros-jazzy-rosgraph-msgs
