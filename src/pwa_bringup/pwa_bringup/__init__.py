"""Scenario launcher, rosbag2 recorder, bag playback and analysis, the reproduce command and
the scenario parameter files.
"""
