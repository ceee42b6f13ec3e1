"""Stages 2-5, the compiler: constraint tables in, generated kernel files out.

Role
    The form compiler.  Its driver (:mod:`.driver`) runs the chain, each
    stage's output the next one's only input:

    ===========================  ======================  ===========================
    stage (module)               in                      out
    ===========================  ======================  ===========================
    derivation (:mod:`.derive`,  ``ConstraintTable``     ``DerivedTable``, the IR:
    :mod:`.coupled`)                                     exact closed forms (SymPy)
    common subexpressions        ``DerivedTable``        ``ReducedTable``: straight-
    (:mod:`.cse`)                                        line blocks, for all targets
    rendering (:mod:`.render`,   ``ReducedTable``,       ``{file name: text}``
    ``targets/``, templates)     a ``Target``
    writing (:mod:`.writing`)    ``{file name: text}``   files, atomically, only on
                                                         change; or the stale ones
    ===========================  ======================  ===========================

    The leg model (:mod:`.leg_model`: Kane's equations of thigh, shank and
    foot, reduced to two straight-line blocks; :func:`~.render.render_leg`)
    goes through the same stages into ``leg_model.py`` / ``leg_model.{h,c}``
    of the built-in build.  :mod:`.build_cache` serves a table's rendered
    files, and the leg model's, while nothing they depend on changed;
    :mod:`.straight_line` is the block every numba module copies to compile
    its closed forms.
In
    Validated tables (:mod:`pspb_codegen.spec`).
Out
    Generated modules and C sources (``generated/``), which
    :mod:`pspb_codegen.kernels` loads; nothing here imports them.
Where new things go
    A new target: a module in ``targets/`` defining one frozen
    :class:`~.render.Target`, its templates in ``templates/``, an entry in
    :data:`TARGETS`.  A new kernel: a template of macros beside the others.
    More from the IR: :mod:`.derive` or :mod:`.cse`, passed on by
    :func:`~.render.table_context`.  This package never imports a consumer
    (``kernels``, ``design``, ``report``).

Names are imported on first use: a ``build`` served by the build cache needs
neither SymPy nor Jinja2 (tested).
"""

from ..common import lazy_names

#: Public name -> the module of this package that defines it.
_DEFINED_IN = {
    "BuildCache": "build_cache",
    "builds_leg": "build_cache",
    "cache_directory": "build_cache",
    "generator_fingerprint": "build_cache",
    "DURATION": "derive",
    "RECIPROCAL": "derive",
    "DerivedTable": "derive",
    "derive_coefficients": "derive",
    "render_gait_c": "gait_export",
    "LegEquations": "leg_model",
    "ReducedLeg": "leg_model",
    "derive_leg": "leg_model",
    "reduce_leg": "leg_model",
    "render_leg": "render",
    "ReducedTable": "cse",
    "reduce_table": "cse",
    "Stages": "progress",
    "Target": "render",
    "render_table": "render",
    "TARGETS": "driver",
    "compile_leg": "driver",
    "compile_table": "driver",
    "plan_build": "driver",
    "resolve_target": "driver",
    "stale_files": "writing",
    "write_files": "writing",
}

__all__ = sorted(_DEFINED_IN)


__getattr__ = lazy_names(__name__, _DEFINED_IN)
