"""hpcfoul_ros: live HPC fouling state and efficiency loss for turbofan engines."""

__version__ = '0.1.0'
