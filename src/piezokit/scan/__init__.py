"""piezokit.scan"""
