"""A recorded trajectory as the truth (``[motion] kind = "track"``, docs/model.md "Recorded track").

:mod:`.io` reads the points (CSV, GPX, KML, or the scenario's waypoints) and checks their times;
:mod:`.fit` fits a spline on the ellipsoid and turns it into the fine legs of the kernels' table.
"""
