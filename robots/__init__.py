"""The URDF files of the shipped robots, package data found with importlib.resources."""
