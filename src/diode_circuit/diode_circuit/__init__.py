"""Tunnel-diode circuit rig of Papers A and B: circuit models, identification, open and closed
loop, PWA verification, rig node.
"""
