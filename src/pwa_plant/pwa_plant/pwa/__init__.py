"""The PWA systems core: piecewise affine functions, cells, simulation, hybrid automata.

ROS-free (numpy and scipy only); every other package builds its PWA models on it.
"""

from .piecewise import PiecewiseAffine1D

__all__ = ['PiecewiseAffine1D']
