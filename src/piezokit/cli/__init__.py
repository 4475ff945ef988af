"""piezokit.cli"""
