"""Build rtcosim's own test FMUs (the C sources beside this file) into .fmu archives.

Each folder here holding a ``modelDescription.xml`` is one FMU; ``common/`` holds the
shared FMI 2 / FMI 3 plumbing (``tf_common.h``, ``tf_fmi2.h``, ``tf_fmi3.h``) that every
FMU's ``build.json`` puts on the include path. Builds are incremental (see
``orchestrator.fmubuild.build_fmu``), so calling this again is cheap.
"""
from __future__ import annotations

from pathlib import Path

from orchestrator.fmubuild import build_fmu

__all__ = ["FMU_NAMES", "SOURCE_DIR", "build_test_fmus"]

SOURCE_DIR = Path(__file__).resolve().parent

FMU_NAMES = (
    "Gain", "Integrator", "Counter", "Feedthrough", "Faulty", "FixedStep", "Loop",
    "Gain3", "Integrator3", "Feedthrough3", "Faulty3", "FixedStep3",
    "TireParams", "TableParams3", "Latch", "Latch3", "Substep3", "Repeat",
    "BouncingBall", "VanDerPol", "TimeEvent", "BouncingBall3", "TimeEvent3", "MassSpring",
)


def build_test_fmus(out_dir, *, force: bool = False) -> dict[str, Path]:
    """Build every test FMU into ``out_dir/<Name>.fmu``; returns ``{name: path}``."""
    out_dir = Path(out_dir)
    return {name: build_fmu(SOURCE_DIR / name, out_dir / f"{name}.fmu", force=force)
            for name in FMU_NAMES}
