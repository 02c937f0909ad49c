"""Which FMI interface runs each component: co-simulation, or Model Exchange with a solver.

The rules (the SSD's ``implementation`` decides where it is given, as SSP 1.0/2.0 say):

    ssd:Component@implementation="ModelExchange"   Model Exchange (the FMU must have it)
    ssd:Component@implementation="CoSimulation"    co-simulation (the FMU must have it; a
                                                   solver given for it is a problem)
    "any" or absent                                co-simulation when the FMU has it and no
                                                   solver is asked for; Model Exchange when
                                                   a solver is given or the FMU has only that

The solver of a Model Exchange component: ``--solver COMP=SPEC`` (``RunOptions.solvers``;
``*`` for every Model Exchange component), else ``rt:Component@solver``, else CVode
(fmpy's SUNDIALS binding). Every problem is reported at load time, one line each.
"""
from __future__ import annotations

from orchestrator.errors import ConfigError
from orchestrator.fmi.description import FmuDescription
from orchestrator.fmi.modelexchange import SolverOptions, cvode_available, parse_solver
from orchestrator.ssp.model import Component

__all__ = ["choose_solver", "check_solver_names"]

ALL = "*"


def check_solver_names(solvers: dict | None, components, problems: list[str]) -> None:
    known = [c.name for c in components]
    for name in solvers or {}:
        if name != ALL and name not in known:
            problems.append(f"--solver {name}: no component of that name (components: {', '.join(known)}; "
                            "'*' gives every Model Exchange component the solver)")


def choose_solver(comp: Component, d: FmuDescription, solvers: dict | None, where: str,
                  problems: list[str]) -> SolverOptions | None:
    """The component's solver (Model Exchange), or None (co-simulation); problems are appended."""
    solvers = solvers or {}
    impl = (comp.implementation or "any").strip()
    title = f"{where}: component '{comp.name}'"
    cli = solvers.get(comp.name)
    spec, origin = ((cli, f"--solver {comp.name}") if cli is not None else
                    (comp.solver, f"{title}: rt:Component@solver") if comp.solver is not None else
                    (solvers.get(ALL), f"--solver {ALL}") if solvers.get(ALL) is not None else (None, ""))
    explicit = cli is not None or comp.solver is not None  # '*' alone does not turn a CS FMU into ME
    if impl == "CoSimulation":
        if not d.has_co_simulation:
            problems.append(f"{title}: implementation=\"CoSimulation\" is asked for, but the FMU has only a Model "
                            "Exchange interface; set implementation=\"ModelExchange\" (or \"any\")")
        elif explicit:
            problems.append(f"{origin}: a solver is given, but the component is to run as CoSimulation "
                            "(ssd:Component@implementation); drop one of the two")
        return None
    if impl not in ("any", "ModelExchange"):
        problems.append(f"{title}: implementation=\"{impl}\" is not supported; use \"CoSimulation\", "
                        "\"ModelExchange\" or \"any\"")
        return None
    wants_me = impl == "ModelExchange" or explicit or not d.has_co_simulation
    if not wants_me:
        return None
    if not d.has_model_exchange:
        what = (f"{origin} asks for a solver" if explicit else "implementation=\"ModelExchange\" is asked for")
        problems.append(f"{title}: {what}, but the FMU has no Model Exchange interface; run it as co-simulation "
                        "(drop the solver / implementation)")
        return None
    try:
        solver = parse_solver(spec, origin) if spec is not None else SolverOptions()
    except ConfigError as exc:
        problems.append(str(exc))
        return None
    if solver.method == "cvode":
        problem = cvode_available()
        if problem is not None:
            problems.append(f"{title}: a Model Exchange FMU needs a solver, and cvode is not usable here: {problem}; "
                            f"give a fixed-step one (--solver {comp.name}=rk4:h=1e-4)")
            return None
    return solver
