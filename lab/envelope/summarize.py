"""Sum `brachia eval` reports for the envelope, per rule set: non-falling trials stopped,
falls stopped while the trial still ran (before the torso is 1.3 m below its bar, the
fall rule's depth: 0.3 m deeper than any good trial's torso goes), and how early."""

import json
import sys

RULE_SETS = {
    "all five rules (the file as shipped)": None,
    "without joint speed": ("support_lost", "free_fall", "angular_rate", "joint_position"),
    "joint speed alone": ("joint_speed",),
}


def stop(e, rules):
    if rules is None:
        return e["envelope_stop_s"]
    times = [e[f"envelope_{r}_s"] for r in rules if e[f"envelope_{r}_s"] is not None]
    return min(times) if times else None


for name, rules in RULE_SETS.items():
    good = good_stopped = falls = caught = 0
    leads = []
    for path in sys.argv[1:]:
        for e in json.load(open(path))["per_episode"]:
            t = stop(e, rules)
            if e["fell"]:
                falls += 1
                if t is not None and t < e["duration_s"]:
                    caught += 1
                    leads.append(round(e["duration_s"] - t, 2))
            else:
                good += 1
                good_stopped += t is not None
    print(f"{name}: non-falling stopped {good_stopped}/{good}"
          f" ({100 * good_stopped / max(good, 1):.1f} %); falls stopped {caught}/{falls}"
          f" ({100 * caught / max(falls, 1):.0f} %), s before the fall ended: {sorted(leads)}")
