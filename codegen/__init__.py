"""Emission of generated C: CasADi's code generator plus jinja2 templates. Never derives."""
