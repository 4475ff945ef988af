"""piezokit.sim"""
