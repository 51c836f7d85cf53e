"""Simulated hydraulic rig (servo valve, differential cylinder: full-order, reduced and PWA
models, environments, sensors) and the PWA systems core library the other packages import.
"""
