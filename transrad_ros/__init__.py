"""transrad_ros: transition radiation in railway tracks (Faragau, Metrikine, van Dalen 2019)."""
__version__ = '0.1.0'
