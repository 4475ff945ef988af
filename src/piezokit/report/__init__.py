"""piezokit.report"""
