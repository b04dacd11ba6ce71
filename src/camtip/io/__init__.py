"""Readers and writers: every file format converts to camtip's internal form here."""
