"""The compiler: IFC model -> climbing map, as a pipeline of pure stages.

load -> classify -> geometry -> walls / markers / frames -> assemble (-> emit, in :mod:`bimclimb.io`).
:func:`bimclimb.compiler.pipeline.compile_model` runs them all.
"""
