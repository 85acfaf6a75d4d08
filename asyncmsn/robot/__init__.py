"""Robots: state arrays, the SimPy process, neighbour selection."""
