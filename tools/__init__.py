"""The commands and their plumbing, above render, authoring and studio.

One module per command (``shapecomp``, ``mesh2shapemap``, ``sketch2shapemap``,
``photo2shapemap``, ``normal2shapemap``, ``shapestudio``), each with
``main(argv=None) -> int``, plus what they share: :mod:`.clitools` (one error
path, common flags), :mod:`.batch` (several inputs, folders, sequences,
workers), :mod:`.paintfiles` (OpenRaster and Photoshop files, render passes),
:mod:`.sequence` (sweeps to GIF/MP4 or numbered frames) and :mod:`.preview`
(a quick look at a shape map).
"""
