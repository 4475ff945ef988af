"""piezokit.cases"""
