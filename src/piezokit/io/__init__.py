"""piezokit.io"""
