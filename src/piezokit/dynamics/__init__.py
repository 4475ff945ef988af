"""piezokit.dynamics"""
