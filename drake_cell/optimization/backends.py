"""The solvers the timing program runs on, one backend each: its options, and what its exit means.

SNOPT (the default) takes the variables' scaling and its derivative line search; IPOPT takes neither (Drake
warns, and ignores the scaling). Each backend says where its solver stopped short of an answer (a kink of the
exact energy, an iteration limit) and whether that was its iteration limit, so that the restart loop of
drake_cell.optimization.timing_program reads one vocabulary whatever the solver.
"""

from __future__ import annotations

import dataclasses as dc
from typing import Literal

from pydrake.solvers import IpoptSolver, MathematicalProgramResult, SnoptSolver, SolverOptions

from drake_cell.errors import DrakeCellError

SolverName = Literal["snopt", "ipopt"]

FEASIBILITY = 1e-8  # SNOPT's major feasibility tolerance, relative: the program's rows are scaled to O(1)
# SNOPT's optimality tolerance for the 434's few variables: at 1e-6 the paper presets' solves took 5 and 7 %
# more evaluations for optima within 5e-10 of E. The free form keeps 1e-6: it stops on its restarts' gains
# (timing_program.FREE_FORM_GAIN).
OPTIMALITY_TOLERANCE = 1e-5
FREE_FORM_OPTIMALITY_TOLERANCE = 1e-6
SNOPT_MAJOR_ITERATIONS = 25  # near a kink SNOPT crawls on: more iterations gain < 1e-8 of E
# The free form's hundreds of variables need more major iterations than the 434's; without regeneration SNOPT
# then crawls along kinks, where more iterations gain about 3e-5 of E for twice the evaluations.
FREE_FORM_MAJOR_ITERATIONS = 200
IPOPT_TOLERANCE = 1e-9
IPOPT_ITERATIONS = 100  # IPOPT crawls along a tangency for tens of thousands of evaluations before it fails

# Where a solver stopped short: SNOPT's info 32 "major iteration limit reached" and 41 "current point cannot be
# improved"; IPOPT's iteration limit, and its other failures (a tiny step, restoration failed, "local
# infeasibility" on a kink at points the exact check finds feasible), told apart by Drake's result only.
SNOPT_STALLED = {32: "SNOPT info 32", 41: "SNOPT info 41"}
SNOPT_ITERATION_LIMIT = 32
IPOPT_STALLED = ("kIterationLimit", "kSolverSpecificError", "kInfeasibleConstraints")


@dc.dataclass(frozen=True)
class Stop:
    """How a solver run ended: short of an answer (``stalled``), at its iteration limit, and in words."""

    stalled: bool
    at_iteration_limit: bool
    outcome: str


class Backend:
    """A solver as the timing program uses it."""

    name: SolverName
    scales_variables: bool  # whether the solver takes the program's variable scaling
    watches_tangencies: bool  # whether its free-form runs are watched for a velocity touching zero

    def solver(self, free_form: bool) -> tuple[SnoptSolver | IpoptSolver, SolverOptions]:
        """The solver and its options (the free form's where ``free_form``)."""
        raise NotImplementedError

    def stop(self, result: MathematicalProgramResult) -> Stop:
        """How the run that gave ``result`` ended."""
        raise NotImplementedError


class Snopt(Backend):
    name: SolverName = "snopt"
    scales_variables = True
    watches_tangencies = True

    def solver(self, free_form: bool) -> tuple[SnoptSolver, SolverOptions]:
        s, options = SnoptSolver(), SolverOptions()
        sid = s.solver_id()
        options.SetOption(sid, "Major feasibility tolerance", FEASIBILITY)
        options.SetOption(sid, "Verify level", -1)  # the gradients are checked by the tests
        if not free_form:
            options.SetOption(sid, "Major optimality tolerance", OPTIMALITY_TOLERANCE)
            options.SetOption(sid, "Major iterations limit", SNOPT_MAJOR_ITERATIONS)
            return s, options
        options.SetOption(sid, "Major iterations limit", FREE_FORM_MAJOR_ITERATIONS)
        options.SetOption(sid, "Major optimality tolerance", FREE_FORM_OPTIMALITY_TOLERANCE)
        options.SetOption(sid, "Hessian full memory", 1)
        # On function values alone it stalls on the Coulomb kinks lower (K = 60, robot alone, T = 3 s: 15.8037 J
        # in 162 evaluations, against 15.8087 J in 103 with the derivative line search).
        options.SetOption(sid, "Nonderivative linesearch", 0)
        return s, options

    def stop(self, result: MathematicalProgramResult) -> Stop:
        info = result.get_solver_details().info  # pyright: ignore[reportAttributeAccessIssue]  # SNOPT's details
        name = result.get_solution_result().name
        said = f" ({SNOPT_STALLED[info]})" if info in SNOPT_STALLED else ""
        return Stop(info in SNOPT_STALLED, info == SNOPT_ITERATION_LIMIT, name + said)


class Ipopt(Backend):
    name: SolverName = "ipopt"
    scales_variables = False
    watches_tangencies = False

    def solver(self, free_form: bool) -> tuple[IpoptSolver, SolverOptions]:
        s, options = IpoptSolver(), SolverOptions()
        options.SetOption(s.solver_id(), "tol", IPOPT_TOLERANCE)
        options.SetOption(s.solver_id(), "max_iter", IPOPT_ITERATIONS)
        options.SetOption(s.solver_id(), "print_level", 0)
        return s, options

    def stop(self, result: MathematicalProgramResult) -> Stop:
        name = result.get_solution_result().name
        return Stop(name in IPOPT_STALLED, name == "kIterationLimit", name)


BACKENDS: dict[str, Backend] = {b.name: b for b in (Snopt(), Ipopt())}


def backend(name: str) -> Backend:
    """The backend of the solver ``name`` ("snopt" or "ipopt"); DrakeCellError naming the choices otherwise."""
    if not isinstance(name, str) or name not in BACKENDS:
        raise DrakeCellError(f"solver {name!r}: expected one of {', '.join(BACKENDS)}")
    return BACKENDS[name]
