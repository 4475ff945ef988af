"""Figures and HTML reports of runs and case studies."""
