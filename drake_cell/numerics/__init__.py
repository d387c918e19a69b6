"""Numerical building blocks with no knowledge of cells: the real roots of many small polynomials
(compiled), the quadrature on a spline's smooth pieces, the samples passed between the pipeline's stages,
piecewise polynomials in normalised time, and Drake symbolic expressions turned into vectorised numpy.
"""

from typing import TYPE_CHECKING

from drake_cell.lazy import lazy_exports

if TYPE_CHECKING:  # what a type checker sees of the lazy names below
    from drake_cell.numerics.piecewise import PiecewiseSpline
    from drake_cell.numerics.polynomial_roots import sign_change_roots_rows, unit_roots_rows
    from drake_cell.numerics.quadrature import gauss_legendre, unit_roots, velocity_extremes, velocity_roots
    from drake_cell.numerics.samples import JointSamples, MotorSamples, Samples
    from drake_cell.numerics.symbolic_numpy import (
        compile_expressions,
        compile_with_derivatives,
        symbolic_inverse_dynamics,
    )

_EXPORTS = {
    "JointSamples": "drake_cell.numerics.samples",
    "MotorSamples": "drake_cell.numerics.samples",
    "PiecewiseSpline": "drake_cell.numerics.piecewise",
    "Samples": "drake_cell.numerics.samples",
    "compile_expressions": "drake_cell.numerics.symbolic_numpy",
    "compile_with_derivatives": "drake_cell.numerics.symbolic_numpy",
    "gauss_legendre": "drake_cell.numerics.quadrature",
    "sign_change_roots_rows": "drake_cell.numerics.polynomial_roots",
    "symbolic_inverse_dynamics": "drake_cell.numerics.symbolic_numpy",
    "unit_roots": "drake_cell.numerics.quadrature",
    "unit_roots_rows": "drake_cell.numerics.polynomial_roots",
    "velocity_extremes": "drake_cell.numerics.quadrature",
    "velocity_roots": "drake_cell.numerics.quadrature",
}
__all__ = [
    "JointSamples",
    "MotorSamples",
    "PiecewiseSpline",
    "Samples",
    "compile_expressions",
    "compile_with_derivatives",
    "gauss_legendre",
    "sign_change_roots_rows",
    "symbolic_inverse_dynamics",
    "unit_roots",
    "unit_roots_rows",
    "velocity_extremes",
    "velocity_roots",
]
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
