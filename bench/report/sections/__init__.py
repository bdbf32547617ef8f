"""The sections of the page, one module each, in the page's order.

``header`` (robot picture, provenance, wall times), ``verdicts``, ``scenario`` (one per
scenario), ``workspace`` (one per workspace analysis), then the paper's figures redone
(``fig4``, ``fig6``, ``tracking``, ``fig9``, ``ats``), then ``integrators``, ``cable_mass``,
``elastic``, ``cable_effects``, ``calibration``, ``pulleys``, ``robots`` (one per library
robot) and ``perf``. Each builder takes the shared :class:`~bench.report.page.Report` and
returns its part of the page's context.
"""
