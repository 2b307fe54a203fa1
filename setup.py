"""drivesim's build: the metadata lives in pyproject.toml; this file stays for tools that call
``setup.py`` and says nothing pyproject.toml cannot."""
from setuptools import setup

setup()
