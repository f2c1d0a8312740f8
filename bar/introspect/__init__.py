"""Looking inside a running stack from another process: status, controllers, interfaces.

:mod:`bar.introspect.views` builds the answers from the stack (in the control thread),
:mod:`bar.introspect.switch` carries out a manual controller switch through the chart,
:mod:`bar.introspect.server` answers them over the stack's Zenoh session and
:mod:`bar.introspect.client` asks (``bar status``, ``bar controllers``, ``bar hardware``).
"""
