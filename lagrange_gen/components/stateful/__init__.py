"""Components with internal coordinates (:class:`lagrange_gen.components.Component`), one file each.

Every module here is imported by :mod:`lagrange_gen.components` when it is imported
(:meth:`~lagrange_gen.common.registry.Registry.discover` of its :data:`~lagrange_gen.components.COMPONENTS`); its component
classes register themselves with :func:`~lagrange_gen.components.register_component` and are
exported as ``lagrange_gen.components.<ClassName>``.  They live in this subpackage, not next to
the force laws, because the force-law contract (``element(force=...)`` of one mass) does not
apply to them: they add coordinates to the model.
"""
