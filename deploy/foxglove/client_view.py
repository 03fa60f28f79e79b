#!/usr/bin/python3
"""What a Foxglove WebSocket client received from spikeservo_viewer during one flight, drawn.

    client_view.py DIR [--out FILE.png]

DIR is what `tests/viewer_client/check_viewer.mjs --save DIR` kept: camera.jpg (the last
foxglove.CompressedImage, decoded as sent) and view.json (the States, Commands, the last
foxglove.SceneUpdate and the status answers). This is the test client's view, not Foxglove's:
the panels are drawn here from the messages the client decoded. Uses Debian's python3-matplotlib.
"""
import argparse
import json
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.image as mpimg  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", type=pathlib.Path)
    ap.add_argument("--out", type=pathlib.Path, help="PNG to write (default DIR/client_view.png)")
    a = ap.parse_args()
    try:
        view = json.loads((a.dir / "view.json").read_text())
    except (OSError, ValueError) as e:
        sys.exit(f"client_view.py: cannot read {a.dir / 'view.json'}: {e}")
    out = a.out or a.dir / "client_view.png"
    states = [s for s in view["states"] if s.get("episode_id") == view.get("episode")]
    commands = [c for c in view.get("commands") or [] if c.get("episode_id") == view.get("episode")]
    switch = view.get("effective_step")

    fig = plt.figure(figsize=(13, 7.5))
    grid = fig.add_gridspec(2, 2, width_ratios=[1.1, 1])
    ax_img = fig.add_subplot(grid[:, 0])
    camera = a.dir / "camera.jpg"
    if camera.exists():
        ax_img.imshow(mpimg.imread(camera))
        ax_img.set_title("/spikeservo/camera_image (last frame received)")
    else:
        ax_img.text(0.5, 0.5, "no camera image received", ha="center")
    ax_img.axis("off")

    ax_path = fig.add_subplot(grid[0, 1])
    path = []
    for entity in (view.get("scene") or {}).get("entities", []):
        for line in entity.get("lines", []):
            if len(line.get("points", [])) > len(path):
                path = line["points"]
    if path:
        ax_path.plot([p["x"] for p in path], [p["z"] for p in path], "-", color="tab:gray",
                     label="scene path (last SceneUpdate)")
    ax_path.plot([s["p_W"][0] for s in states], [s["p_W"][2] for s in states], ".", ms=3,
                 color="tab:blue", label="States received")
    ax_path.set_xlabel("x_W [m]")
    ax_path.set_ylabel("z_W [m]")
    ax_path.set_title("/spikeservo/scene and /spikeservo/state")
    ax_path.legend(loc="best", fontsize=8)
    ax_path.set_aspect("equal", adjustable="datalim")

    ax_cmd = fig.add_subplot(grid[1, 1])
    for source, colour in (("external", "tab:purple"), ("expert", "tab:blue"), ("snn", "tab:orange")):
        cs = [c for c in commands if c["source"] == source]
        if cs:
            ax_cmd.plot([c["step"] for c in cs], [c["v_W"][0] for c in cs], ".", ms=3, color=colour,
                        label=f"v_x from {source}")
    if switch is not None:
        # Both sources answer every State; physics applies the selected one's.
        ax_cmd.axvline(switch, color="k", ls="--", lw=1, label=f"physics applies the expert's from step {switch}")
    ax_cmd.set_xlabel("control step")
    ax_cmd.set_ylabel("commanded v_x [m/s]")
    ax_cmd.set_title("/spikeservo/command")
    ax_cmd.legend(loc="best", fontsize=8)

    answers = "; ".join(view.get("statuses") or [])
    fig.suptitle(f"What Foxglove's ws-protocol client received, episode {view.get('episode')} "
                 f"({len(states)} States, {len(commands)} Commands)\nstatus: {answers}", fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    print(out)


if __name__ == "__main__":
    main()
