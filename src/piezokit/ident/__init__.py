"""piezokit.ident"""
