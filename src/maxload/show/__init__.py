"""Figures (matplotlib, :mod:`~maxload.show.plots`) and playback (meshcat, :mod:`~maxload.show.viz`).

Both import their heavy libraries inside the functions that need them, so
``import maxload`` stays fast and headless.
"""
