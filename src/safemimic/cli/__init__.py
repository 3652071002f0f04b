"""Thin command-line entry points: each verb parses its arguments and calls library code."""
