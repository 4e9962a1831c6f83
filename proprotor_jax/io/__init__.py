"""Input/output: results files. (Configs are read by proprotor_jax.settings.)"""

from .results import build_result_record, load_result, write_result

__all__ = ["build_result_record", "write_result", "load_result"]
