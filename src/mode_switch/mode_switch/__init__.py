"""Supervisor that switches position and force control with a hysteresis relay (or the other
switching functions of Chapter 3), and the references of each scenario.
"""
