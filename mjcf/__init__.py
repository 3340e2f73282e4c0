"""The generated MJCF models of the shipped parameter sets (regenerate: ``skidder mjcf``).

``MJCF_DIR / "table3.xml"`` etc. load with plain ``mujoco.MjModel.from_xml_path``;
tests/test_engine_structure.py fails when they are out of date with skidder.bridge.engine.
"""

from pathlib import Path

__all__ = ["MJCF_DIR"]

MJCF_DIR = Path(__file__).resolve().parent
