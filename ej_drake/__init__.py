"""ej-drake: Drake systems for controlling elastic-joint robots.

Implements Keppler et al. (CDC 2016), Ott et al. (IROS 2006) and Giusti et al.
(T-RO) as pydrake LeafSystems on one port contract; see README.md.
"""

__version__ = "0.1.0"


def register_controller(config_type, builder, sampled=False, storage=None):
    """Make your own controller a scenario YAML entry (``!ClassName``); see
    :func:`ej_drake.scenario.plugins.register_controller`."""
    from ej_drake.scenario.plugins import register_controller as register

    register(config_type, builder, sampled=sampled, storage=storage)
