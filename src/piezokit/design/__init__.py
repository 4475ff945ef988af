"""piezokit.design"""
