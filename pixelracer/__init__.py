"""pixelracer: a fast racing simulator and a vision-based RL racing agent.

Layers (each imports only those to its left): sim -> render -> env -> agent -> train -> analysis.
"""
__version__ = "0.1.0"
