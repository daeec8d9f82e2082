"""Unit conversions used at the human-facing boundaries (config keys and text).

Everything inside rotor_twin is SI: rad/s, N, m, s.  rpm appears only in config keys whose names
say so (``speed_rpm``) and in printed or plotted text.
"""
import math

__all__ = ["RPM_TO_RAD_S", "RAD_S_TO_RPM", "DEG_TO_RAD", "RAD_TO_DEG"]

RPM_TO_RAD_S = 2.0 * math.pi / 60.0
RAD_S_TO_RPM = 60.0 / (2.0 * math.pi)
DEG_TO_RAD = math.pi / 180.0
RAD_TO_DEG = 180.0 / math.pi

