"""Puts this folder on sys.path so the DDS tests can import behavior_dds."""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
