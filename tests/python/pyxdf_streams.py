"""Prints what pyxdf reads of an XDF file, as JSON, for the session_xdf tests.

Usage: python3 pyxdf_streams.py FILE.xdf

For each stream: its name, type, channel format, nominal rate, channel labels (from
desc/channels), sample count, first and last time stamp (clock offsets applied, no
dejittering), the footer's sample count, and for string streams the first value.
"""

import json
import sys

import pyxdf


def first(element, key, default=None):
    value = element.get(key) if isinstance(element, dict) else None
    return value[0] if value else default


def main(path):
    streams, header = pyxdf.load_xdf(path, dejitter_timestamps=False)
    out = []
    for stream in streams:
        info = stream["info"]
        desc = first(info, "desc") or {}
        channels = first(desc, "channels") or {}
        labels = [first(c, "label", "") for c in (channels.get("channel", []) if channels else [])]
        stamps = stream["time_stamps"]
        series = stream["time_series"]
        footer = (stream.get("footer") or {}).get("info") or {}
        out.append(
            {
                "name": first(info, "name"),
                "type": first(info, "type"),
                "format": first(info, "channel_format"),
                "nominal_srate": float(first(info, "nominal_srate")),
                "channel_count": int(first(info, "channel_count")),
                "labels": labels,
                "samples": len(stamps),
                "first": float(stamps[0]) if len(stamps) else None,
                "last": float(stamps[-1]) if len(stamps) else None,
                "footer_samples": int(first(footer, "sample_count", -1)) if footer else None,
                "first_value": series[0][0] if len(stamps) and first(info, "channel_format") == "string" else None,
                "values_shape": [len(series), len(series[0]) if len(series) else 0],
            }
        )
    version = first(header.get("info", {}), "version")
    print(json.dumps({"version": version, "streams": out}))


if __name__ == "__main__":
    main(sys.argv[1])
