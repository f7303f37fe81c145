"""Write examples/flight/flight.csv from the recorded IGC file beside it (a REAL flight).

The source is ``examples/flight/2022_06_26_01-1718.IGC``, copied byte for byte from the sdist
of the PyPI package igc2kml 0.1.0 (``sample_files/2022_06_26_01-1718.IGC``; MIT licence,
Copyright (c) 2022 Michael Scherbela, ``examples/flight/LICENSE-igc2kml``): a paraglider
flight from the Sonnwendstein launch (Lower Austria) on 26 June 2022, logged at 1 Hz by a
SkyDrop vario (Quectel L80 GPS, WGS-84 datum), 883 fixes over 888 s. examples/README.md says
what the flight is and what was changed.

Trimmed: the logger's static hold is dropped -- the 29 fixes at the launch before the first
move, which repeat one position, and the 15 after the touchdown (a fix identical in position to
the next one at the start, to the one before at the end): 839 fixes over 843 s remain, from
the launch run to the touchdown. A minute of one repeated position says nothing of the flight.

Otherwise the conversion changes nothing but the notation: each B record (fix) becomes one row of
time (ISO 8601, UTC: the header's date HFDTE with the fix's HHMMSS), latitude and longitude
[deg] (DDMMmmm / DDDMMmmm with N/S, E/W: degrees + thousandths of a minute / 60000, written
with 9 decimals, 1e-4 m) and the GNSS altitude [m] (the record's last five digits). The
altitude is the logger's, above the geoid (header HFALGALTGPS:GEO), used as the height: no
geoid model is applied (about 50 m here, nearly constant over the 7 km flown). All fixes have
validity A; the pressure altitude, the I/L/G records and the header are not
used. ``python examples/make_flight.py`` rewrites the CSV.
"""
from __future__ import annotations

import re
from datetime import date, datetime, timedelta, timezone
from pathlib import Path

HERE = Path(__file__).resolve().parent / "flight"
IGC = HERE / "2022_06_26_01-1718.IGC"
CSV = HERE / "flight.csv"
#: a B record: time HHMMSS, latitude DDMMmmm N/S, longitude DDDMMmmm E/W, validity,
#: pressure altitude, GNSS altitude [m] (the IGC specification's fixed columns)
B = re.compile(r"^B(\d{2})(\d{2})(\d{2})(\d{2})(\d{5})([NS])(\d{3})(\d{5})([EW])([AV])([-\d]\d{4})([-\d]\d{4})")


def fixes(path: Path = IGC):
    """(UTC datetime, latitude [deg], longitude [deg], GNSS altitude [m]) of every B record.

    The day rolls over when a fix's time of day is earlier than the one before (midnight UTC)."""
    day = None
    last = None
    for line in path.read_text(encoding="ascii").splitlines():
        if line.startswith("HFDTE"):
            d = re.search(r"(\d{2})(\d{2})(\d{2})", line[5:])
            day = date(2000 + int(d.group(3)), int(d.group(2)), int(d.group(1)))
        m = B.match(line)
        if not m:
            continue
        if day is None:
            raise ValueError(f"{path}: a B record before the HFDTE date")
        hh, mi, ss, lad, lam, ns, lod, lom, ew, _, _, galt = m.groups()
        t = datetime(day.year, day.month, day.day, int(hh), int(mi), int(ss), tzinfo=timezone.utc)
        if last is not None and t < last:
            day += timedelta(days=1)
            t += timedelta(days=1)
        last = t
        lat = (int(lad) + int(lam) / 60000.0) * (1 if ns == "N" else -1)
        lon = (int(lod) + int(lom) / 60000.0) * (1 if ew == "E" else -1)
        yield t, lat, lon, float(int(galt))


def airborne(rows: list) -> list:
    """``rows`` without the logger's static hold: from the first fix whose position differs from
    the next one's to the last whose position differs from the one before."""
    pos = [r[1:3] for r in rows]
    i0 = next(i for i in range(len(rows) - 1) if pos[i] != pos[i + 1])
    i1 = next(i for i in range(len(rows) - 1, 0, -1) if pos[i] != pos[i - 1])
    return rows[i0:i1 + 1]


def main(path: Path = CSV) -> None:
    rows = airborne(list(fixes()))
    with open(path, "w", encoding="utf-8", newline="\n") as f:
        f.write("# A REAL recorded flight: a paraglider from the Sonnwendstein launch (Austria), 2022-06-26,\n")
        f.write("# 1 Hz fixes of a SkyDrop vario (GPS WGS-84; altitude: the GNSS altitude above the geoid).\n")
        f.write("# Source: the PyPI package igc2kml 0.1.0, sample_files/2022_06_26_01-1718.IGC (the copy beside\n")
        f.write("# this file), MIT licence, Copyright (c) 2022 Michael Scherbela (LICENSE-igc2kml beside this file).\n")
        f.write("# Changed: trimmed to the airborne part (the logger's static hold before the launch run and after\n")
        f.write("# the touchdown dropped) and the notation (B records -> CSV), by examples/make_flight.py; see\n")
        f.write("# examples/README.md.\n")
        f.write("time,latitude [deg],longitude [deg],altitude [m]\n")
        for t, lat, lon, h in rows:
            f.write(f"{t.isoformat().replace('+00:00', 'Z')},{lat:.9f},{lon:.9f},{h:.0f}\n")


if __name__ == "__main__":
    main()
