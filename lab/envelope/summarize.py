"""Sum `brachia eval` reports for the envelope, per rule set: non-falling trials stopped,
falls stopped while the trial still ran (before the torso is 1.3 m below its bar, the
fall rule's depth: 0.3 m deeper than any good trial's torso goes), and how early."""

import json
import sys

RULE_SETS = {
    "all five rules (the file as shipped)": None,
    "without joint speed": ("support_lost", "free_fall", "angular_rate", "joint_position"),
    "joint speed alone": ("joint_speed",),
    # support_lost on the simulator's true hook heights (eval's support_lost_truth_s, in
    # reports from when the rule reads the IMU-and-encoder estimate) in place of the
    # estimate's
    "without joint speed, support lost on the true heights": (
        "support_lost_truth", "free_fall", "angular_rate", "joint_position"),
}


def rule_time(e, rule):
    """When ``rule`` fired in trial ``e`` (None: never, or not in this report)."""
    key = "support_lost_truth_s" if rule == "support_lost_truth" else f"envelope_{rule}_s"
    return e.get(key)


def stop(e, rules):
    if rules is None:
        return e["envelope_stop_s"]
    times = [rule_time(e, r) for r in rules if rule_time(e, r) is not None]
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
