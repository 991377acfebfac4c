"""Build hook of the C extension (metadata live in pyproject.toml): cffi compiles libtwr
from csrc/ into ``twr._libtwr`` during ``pip install``."""

from setuptools import setup

setup(cffi_modules=["tools/libtwr_cffi.py:ffibuilder"])
