"""The demo's one-page report: `report.md` (files beside it) and `report.html` (self-contained: images, gif and
videos embedded), both built from the same blocks so they say the same numbers."""

from __future__ import annotations

import base64
import html
import platform
import re
import time
from dataclasses import dataclass
from pathlib import Path

from omniclone.demo.config import STAGES, DemoConfig
from omniclone.embodiment.task_layout import TASK_STRINGS


@dataclass
class Table:
    header: list[str]
    rows: list[list[str]]


@dataclass
class Media:
    path: Path
    caption: str


Block = str | Table | Media  # a str is a paragraph (Markdown inline: **bold**, `code`)


def _ms(v, digits: int = 1) -> str:
    return "-" if v is None else f"{v:.{digits}f} ms"


def _pct(d: dict | None, key: str, digits: int = 2) -> str:
    return "-" if not d or d.get(key) is None else f"{d[key]:.{digits}f}"


def _loss_plot(losses: list, path: Path) -> Path | None:
    if not losses:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps, values = zip(*losses)
    fig, ax = plt.subplots(figsize=(6, 3.2))
    ax.plot(steps, values, marker=".", lw=1)
    ax.set_xlabel("training step")
    ax.set_ylabel("ACT loss (L1 + KL)")
    ax.set_yscale("log")
    ax.set_title("ACT post-training from scratch on the recorded episodes")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def build_sections(out: Path, results: dict, timings: dict, config: DemoConfig) -> list[tuple[str, list[Block]]]:
    sections: list[tuple[str, list[Block]]] = []
    total = sum(timings.values())
    stage_rows = [[s, f"{timings[s]:.1f} s" if s in timings else "skipped"] for s in STAGES if s != "report" or s in timings]
    sections.append(("Run", [
        f"{time.strftime('%Y-%m-%d %H:%M')} on {platform.processor() or platform.machine()}, {_cpus()} CPU cores, "
        f"Python {platform.python_version()}; stages timed here: **{total:.0f} s** (report stage excluded from its own figure).",
        Table(["stage", "wall time"], stage_rows),
    ]))

    rollout = results.get("rollout")
    if rollout:
        fell = "kept up to the end" if rollout["fell_at_s"] is None else f"fell at {rollout['fell_at_s']:.2f} s"
        sections.append(("The robot", [
            f"The default tracker following the retargeted clip in the MuJoCo G1 (physics, PD at 200 Hz, policy at 50 Hz), "
            f"from the clip's first frame, {rollout['seconds']:.1f} s: tracked {rollout['tracked_s']:.2f} s by the OmniBench rule "
            f"(mean tracked-body error <= 0.5 m, no fall), {fell}; global MPJPE over the tracked frames {rollout['mpjpe_global_mm']:.0f} mm.",
            Media(Path(rollout["gif"]), "tracker in physics (gif)"),
            Media(Path(rollout["video"]), "tracker in physics (mp4)"),
            Media(Path(rollout["reference_video"]), "the retargeted reference, posed kinematically (mp4)"),
            Media(Path(rollout["head_camera"]), "head camera at the end of the rollout"),
        ]))

    rec, v = results.get("record"), results.get("vla")
    if rec:
        sections.append((f"The task: {rec['task']}", _task_blocks(rec, v, results.get("task_media"))))

    r = results.get("retarget")
    if r:
        ee = ", ".join(f"{k.removesuffix('_link')} {mm:.0f}" for k, mm in r["end_effector_error_mm"].items() if "wrist" in k or "ankle" in k)
        sections.append(("1. Retargeting", [
            f"`{r['bvh']}`: {r['skeleton']} skeleton, {r['human_frames']} frames at {r['human_fps']:g} fps, operator about "
            f"{r['operator_height_m']:.2f} m; retargeted offline to **{r['frames']} frames at {r['fps']:g} Hz ({r['duration_s']:.1f} s)** "
            f"at {r['frames_per_s']:.0f} frames/s, saved as `{r['clip']}`.",
            f"Lowest foot point {r['lowest_foot_point_cm']:+.1f} cm, stance foot speed {r['stance_foot_speed_mps']:.3f} m/s, "
            f"joints outside limits {r['joints_outside_limits']}; mean distance to the scaled human (mm): {ee}.",
        ]))

    if rec:
        robot = rec["robot"]
        feats = [[k, spec["dtype"], "x".join(str(n) for n in spec["shape"])] for k, spec in rec["features"].items()]
        tasks = sorted({t for strings in rec["task_strings"] for t in strings})
        sections.append(("2. Recording the task", [
            f"`omniclone task record {rec['task']}`'s job: a scripted operator plans each episode from the layout it sees "
            "(reach, grasp, lift, carry, place, release, retract), realises it with whole-body IK while watching the robot's "
            "hand, and streams it over UDP on loopback through the teleop receiver and FIFO into the `omniclone_g1` sim robot "
            f"in the `{rec['task']}` scene, driven by its {robot.get('controller')} tracker; LeRobot's record loop wrote the "
            "dataset, one row per lock-step tick, and each episode's row of `meta/episodes` holds the task's verdict.",
            f"**Dataset** `{rec['root']}`: **{rec['episodes']} episodes, {rec['frames']} frames at {rec['fps']:g} fps** "
            f"(frames per episode {', '.join(map(str, rec['episode_frames']))}; {rec['wall_s']:.0f} s of recording), "
            f"task string \"{'; '.join(tasks)}\".",
            Table(["episode", "layout seed", "frames", "verdict", "cube to target (cm)"],
                  [[str(e), str(f["task_seed"]), str(n), "success" if f["task_success"] else f["task_failure"],
                    f"{100 * f['task_object_xy_error_m']:.1f}"]
                   for e, (f, n) in enumerate(zip(rec["per_episode"], rec["episode_frames"]))]),
            Table(["feature", "dtype", "shape"], feats),
            f"Robot control loop: {robot.get('ticks')} ticks, {robot.get('deadline_misses')} deadline misses, "
            f"{robot.get('falls')} falls; head camera {robot.get('camera_frames')} frames rendered, {robot.get('camera_dropped')} dropped.",
        ]))

    if v:
        t, e = v["train"], v["eval"]
        plot = _loss_plot(t.get("losses") or [], out / "media" / "vla_loss.png")
        image = "x".join(map(str, t["image_shape"][1:])) if t.get("image_shape") else "-"
        blocks: list[Block] = [
            f"ACT from scratch with `{Path(t['recipe']).name}`: **{t['steps']} steps**, batch {t['batch_size']}, width {t.get('dim_model')}, "
            f"head camera at {image} (the recipe's images.size: vla-train's dataset view holds downscaled videos), state and action "
            f"47 values, chunk {t['chunk_size']}; {t['wall_s']:.0f} s ({t['s_per_step']:.2f} s per step with start-up) on "
            f"{t['threads']} CPU threads; loss {t['first_loss']:.3g} -> **{t['last_loss']:.3g}**. Command: `{t['command']}`.",
        ]
        if plot:
            blocks.append(Media(plot, "ACT training loss"))
        blocks += [
            f"Evaluated with `{e['command']}`: each trial draws a layout none of the recorded episodes had (seeds "
            f"{', '.join(map(str, e['seeds']))}), stands the G1 in front of it and serves the policy through vla-serve's loop "
            f"(chunk {e['chunk']}, exec {e['exec']}, the FK bridge and the {e['controller']} tracker at 50 Hz in real time) until "
            f"the success rule holds or {e['max_seconds']:g} s pass ({e['wall_s']:.0f} s in all).",
            Table(["trial", "layout seed", "verdict", "time to success", "chunks executed", "chunks rejected", "inference p50"],
                  [[str(i), str(r["seed"]), "success" if r["success"] else r["failure"],
                    "-" if r["time_to_success_s"] is None else f"{r['time_to_success_s']:.1f} s", str(r["chunks_executed"]),
                    str(r.get("chunks_invalid", "-")), _ms(r["inference_latency_ms_p50"], 0)] for i, r in enumerate(e["per_trial"])]),
        ]
        sections.append(("3. VLA post-training and task evaluation", blocks))

    b = results.get("bench")
    if b:
        files = b["files"]
        rows = [[p, str(o["episodes"]), f"{100 * o['sr']:.1f}", str(o["falls"]), _num(o["mpjpe_global_mm"]), _num(o["mpjpe_root_mm"])]
                for p, o in b["overall"].items()]
        blocks = [
            f"{b['clips_per_stratum']} procedural clips per stratum ({b['clips']} clips, suite seed 0; built in {b['build_s']:.0f} s), "
            f"each policy on every clip in G1Sim ({b['run_s']:.0f} s). SR: share of episodes with no fall and mean tracked-body "
            "error <= 0.5 m to the end; MPJPE over successful episodes.",
            Table(["policy", "episodes", "SR %", "falls", "MPJPE global (mm)", "MPJPE root-relative (mm)"], rows),
            Media(Path(files["radar_sr"]), "SR per stratum"),
            Media(Path(files["radar_mpjpe"]), "MPJPE per stratum"),
            f"Per-stratum tables: `{files['markdown']}` (also `{files['csv']}`, `{files['json']}`).",
        ]
        tables = _markdown_tables(Path(files["markdown"]).read_text())
        blocks += _section_tables(tables, ("Mini OmniBench", "Falls per stratum (anchor height error > 0.25 m)"))
        sections.append(("4. Mini OmniBench", blocks))

    if v or rollout:
        rows = []
        if rollout:
            rows.append(["tracker `act` (default tracker, ONNX on the CPU)", _ms(rollout["act_ms"].get("p50"), 2), _ms(rollout["act_ms"].get("p99"), 2)])
        if v:
            p50s = sorted(r["inference_latency_ms_p50"] for r in v["eval"]["per_trial"] if r["inference_latency_ms_p50"] is not None)
            if p50s:
                rows.append([f"VLA inference (ACT chunk of {v['train']['chunk_size']}, policy process; median of the eval trials' p50)",
                             _ms(p50s[len(p50s) // 2], 0), "-"])
        sections.insert(1, ("Latency at a glance", [Table(["what", "p50", "p99"], rows)]))
    return sections


def _task_blocks(rec: dict, v: dict | None, media: dict | None) -> list[Block]:
    """The task's SR table as the paper gives it (policy, trials, SR), the failures, and the task's videos."""
    rows = [["scripted operator (the demonstrator; the recorded episodes)", str(rec["episodes"]), _sr(rec["success_rate"])]]
    failures = ["**Failures of the scripted operator:** " + ("none" if not rec["failures"] else
                "; ".join(f"layout {seed}: {why}" for seed, why in rec["failures"].items())) + "."]
    if v:
        e = v["eval"]
        rows.append([f"ACT, {v['train']['steps']} steps from scratch (`omniclone task eval`, unseen layouts)", str(e["trials"]),
                     _sr(e["success_rate"])])
        reasons = "; ".join(f"{n} of {e['trials']} trials {why}" for why, n in sorted(e["failure_reasons"].items(), key=lambda kv: -kv[1]))
        median = e.get("time_to_success_s_median")
        failures.append("**Failures of ACT:** " + (reasons or "none") + ("" if median is None else f"; median time to success {median:.1f} s") + ".")
    blocks: list[Block] = [
        f"Scene: {TASK_STRINGS[rec['task']]} (table, cube and target zone drawn per episode from the layout seed; the G1's "
        "hands with fingers). SR: share of episodes or trials that end with the cube resting in the zone, released, the robot upright.",
        Table(["policy", "trials", "SR"], rows),
        *failures,
    ]
    if media:
        head, third = media["head_camera"], media["third_person"]
        verdict = "success" if rec["per_episode"][head["episode"]]["task_success"] else rec["per_episode"][head["episode"]]["task_failure"]
        own = "success" if third["success"] else third["failure"]
        blocks += [
            Media(Path(head["video"]), f"recorded episode {head['episode']}'s head camera, {head['seconds']:.1f} s at "
                                       f"{head['fps']:g} fps (layout {rec['per_episode'][head['episode']]['task_seed']}: {verdict})"),
            Media(Path(third["video"]), f"the same operator on layout {third['seed']} straight on G1Sim, third person "
                                        f"(no network, its own verdict: {own})"),
        ]
    return blocks


def _sr(rate: float) -> str:
    return f"{100 * rate:.1f} %"


def _num(x) -> str:
    return "-" if x is None else f"{x:.0f}"


def _cpus() -> int:
    import os

    return os.cpu_count() or 1


def _section_tables(tables: list[tuple[str, Table]], headings: tuple[str, ...]) -> list[Block]:
    out: list[Block] = []
    for heading in headings:
        mine = [t for h, t in tables if h == heading]
        if mine:
            out.append(f"**{heading}** (SR % | global MPJPE mm per stratum)" if heading == headings[0] else f"**{heading}**")
            out += mine
    return out


def _markdown_tables(text: str) -> list[tuple[str, Table]]:
    """The pipe tables of a Markdown file, each with the heading above it."""
    blocks: list[tuple[str, Table]] = []
    lines = text.splitlines()
    i = 0
    heading = None
    while i < len(lines):
        line = lines[i]
        if line.startswith("#"):
            heading = line.lstrip("#").strip()
        if line.startswith("|") and i + 1 < len(lines) and re.match(r"^\|[-:| ]+\|$", lines[i + 1]):
            header = [c.strip() for c in line.strip("|").split("|")]
            rows = []
            i += 2
            while i < len(lines) and lines[i].startswith("|"):
                rows.append([c.strip() for c in lines[i].strip("|").split("|")])
                i += 1
            blocks.append((heading or "", Table(header, rows)))
            continue
        i += 1
    return blocks


# -- writers ---------------------------------------------------------------------------------------


def _md_block(block: Block, out: Path) -> str:
    if isinstance(block, Table):
        head = "| " + " | ".join(block.header) + " |"
        rule = "|" + "---|" * len(block.header)
        return "\n".join([head, rule] + ["| " + " | ".join(r) + " |" for r in block.rows])
    if isinstance(block, Media):
        rel = _rel(block.path, out)
        if block.path.suffix == ".mp4":
            return f"[{block.caption}]({rel})"
        return f"![{block.caption}]({rel})"
    return block


def _rel(path: Path, out: Path) -> str:
    try:
        return str(Path(path).resolve().relative_to(out.resolve()))
    except ValueError:
        return str(path)


_MIME = {".png": "image/png", ".gif": "image/gif", ".mp4": "video/mp4"}


def _inline(text: str) -> str:
    text = html.escape(text, quote=False)
    text = re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", text)
    return re.sub(r"`(.+?)`", r"<code>\1</code>", text)


def _html_block(block: Block) -> str:
    if isinstance(block, Table):
        head = "".join(f"<th>{_inline(h)}</th>" for h in block.header)
        rows = "".join("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>" for r in block.rows)
        return f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>"
    if isinstance(block, Media):
        data = base64.b64encode(Path(block.path).read_bytes()).decode()
        src = f"data:{_MIME.get(block.path.suffix, 'application/octet-stream')};base64,{data}"
        if block.path.suffix == ".mp4":
            body = f'<video controls loop muted playsinline src="{src}"></video>'
        else:
            body = f'<img alt="{html.escape(block.caption)}" src="{src}">'
        return f"<figure>{body}<figcaption>{html.escape(block.caption)}</figcaption></figure>"
    return f"<p>{_inline(block)}</p>"


_CSS = """body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222;line-height:1.45}
table{border-collapse:collapse;margin:.6em 0;font-size:.88em}td,th{border:1px solid #ccc;padding:.2em .5em;text-align:right}
td:first-child,th:first-child{text-align:left}figure{display:inline-block;margin:.4em;vertical-align:top}
img,video{max-width:520px;border:1px solid #ddd}figcaption{font-size:.85em;color:#555}code{background:#f3f3f3;padding:0 .2em}"""


def write_report(out: Path, results: dict, timings: dict, config: DemoConfig) -> dict[str, Path]:
    out = Path(out)
    sections = build_sections(out, results, timings, config)
    title = "OmniClone demo on the simulated G1"
    md = [f"# {title}", ""]
    body = [f"<h1>{html.escape(title)}</h1>"]
    for heading, blocks in sections:
        md += [f"## {heading}", ""]
        body.append(f"<h2>{html.escape(heading)}</h2>")
        for block in blocks:
            md += [_md_block(block, out), ""]
            body.append(_html_block(block))
    paths = {"markdown": out / "report.md", "html": out / "report.html"}
    paths["markdown"].write_text("\n".join(md))
    paths["html"].write_text(f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
                             f"<style>{_CSS}</style></head><body>{''.join(body)}</body></html>\n")
    return paths
