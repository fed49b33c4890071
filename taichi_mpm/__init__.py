"""taichi_mpm: an explicit material-point-method sandbox in Taichi for comparing
standard and selective integration (Andersen, Andersen & Damkilde, NSCM-22, 2009).

Importing the package does not call ``ti.init``; the CLI (or your script) does.
"""
from .config import Config, ConfigError, Plane, Support
from .scenarios import SCENARIOS, build_solver, get_scenario
from .schemes import Scheme

__version__ = "0.1.0"

__all__ = ["Config", "ConfigError", "Plane", "Support", "SCENARIOS", "Scheme", "build_solver",
           "get_scenario", "__version__"]
