"""Emission of generated C: the function table, CasADi's code generator plus jinja2 templates.

Never derives on its own: the table's rows name their derivations in ``tricept.derive``, and
:func:`generate` is the one entry point from a model to its C tree.
"""
