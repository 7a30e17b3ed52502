"""Deliberately broken plugins: the conformance suite must fail each on the check named in its docstring.

They are never registered through entry points; the tests hand the classes to
``modcore.testing`` directly, as a plugin author's test would.
"""
