"""The compiler's backends, one module per target language, each one frozen
:class:`~pspb_codegen.compiler.render.Target` (printer, templates, header, filters).

:data:`~.numba.NUMBA` (``build``, the default) and :data:`~.c.C99`
(``build --target c``).  A target imports nothing but :mod:`..render`, and no
target knows another.
"""
