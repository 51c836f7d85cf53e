"""Integral-error, feed-forward and state-feedback control with the static dead-zone
compensator and the control-value low-pass filter; gain design and stability analysis.
"""
