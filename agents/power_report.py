"""Power report of a controller on a scenario: what someone sizing motors and batteries needs.

::

    python -m agents.power_report --env wtim_gym/SlopeTraversal-v0 --policy heuristic:slip \\
        --env-kwargs '{"slope_deg": 15}' --seed 0 --episodes 1 --out runs/power/slope15_slip

    python -m agents.power_report --env wtim_gym/SinkageEscape-v0 \\
        --policy runs/ppo_sinkage_s0/final_model.zip --out runs/power/sinkage_ppo

``--policy`` takes the specs of :mod:`agents.evaluate` (``random``, ``open_loop``,
``heuristic:<name>``, a model ``.zip``).

Writes to ``--out``:

* ``power_report.md`` — the summary tables (per episode and per motor);
* ``power_report.json`` — the same numbers, the motor parameters and envelope, and the time
  series (per motor: current, power, torque, wheel speed, voltage; bus power);
* ``power_timeseries.png`` — current and electrical power per motor and the bus power;
* ``operating_points.png`` — a 2-D histogram of the motors' operating points (wheel speed,
  wheel torque) over the torque–speed envelope of the motor + gearbox at the bus voltage
  (:meth:`wtim_gym.sim.motor.MotorBank.steady_state_torque` at ±V_max, which includes the
  driver's current limit), with the current-limit torque ``k_t I_max N η``.

Quantities: per motor, peak and RMS wheel torque [N m], peak and RMS current [A], mean and peak
electrical power V·I [W] (negative: returned) and the energy it draws [J]; per episode, the
propulsion energy drawn from the bus [J] (``info["energy"]``, integrated by the simulation at
the physics rate), distance made good [m], energy per metre [J/m], cost of transport, mean and
peak bus power [W] (``info["power"]``: the motors' drawn power, no regeneration credited), the
fraction of samples above the current-limit torque, and Wh per 100 m. The per-motor series are
sampled once per control step (the last physics step's values), so their RMS and peaks are
estimates at the control rate; the episode energy is exact.

The motor channels come from ``info`` (``motor_current`` always; ``motor_torque``,
``motor_voltage``, ``motor_power``, ``motor_speed`` [rad/s, motor side] when the environment
provides them). Until it does, they are read from the simulation's motor readout after each step
(:meth:`wtim_gym.sim.simulation.Simulation.motor_readout`) — the only place this module looks
behind ``info``.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from agents.cli import fmt_or_dash as _f
from agents.cli import jsonable, positive_int, run
from agents.evaluate import SB3Policy, make_env, make_policy, pyplot, save_figure
from agents.rollout import run_episode

__all__ = ["motor_envelope", "power_report", "record_episode"]

CHANNELS = ("current", "torque", "voltage", "power", "omega_motor")
INFO_KEYS = {"current": "motor_current", "torque": "motor_torque", "voltage": "motor_voltage",
             "power": "motor_power", "omega_motor": "motor_speed"}


def _motor_bank(env):
    from wtim_gym.sim.motor import MotorBank

    return MotorBank.from_rover_config(env.unwrapped.rover_cfg)


def motor_envelope(bank, n: int = 201) -> dict[str, Any]:
    """Torque–speed envelope of motor 0 of ``bank`` at the wheel: wheel speed grid [rad/s] and
    the max / min wheel torque [N m] at +V_max / −V_max (current limit included)."""
    w_nl = float(bank.no_load_speed[0])
    w = np.linspace(-1.15 * w_nl, 1.15 * w_nl, n)
    vmax = float(bank.V_max[0])
    tau_hi = np.array([bank.steady_state_torque(vmax, np.full(bank.n, x))[0] for x in w])
    tau_lo = np.array([bank.steady_state_torque(-vmax, np.full(bank.n, x))[0] for x in w])
    p = bank.params[0]
    return {"wheel_speed": w, "torque_max": tau_hi, "torque_min": tau_lo,
            "current_limit_torque": float(p.max_continuous_torque),
            "stall_torque": float(p.stall_torque), "no_load_speed": w_nl,
            "params": {"k_t": p.k_t, "R": p.R, "gear_ratio": p.gear_ratio,
                       "efficiency": p.efficiency, "V_max": p.V_max, "I_max": p.I_max,
                       "viscous": p.viscous, "coulomb": p.coulomb, "name": p.name}}


def record_episode(env, policy, seed: int) -> dict[str, Any]:
    """One episode (:func:`agents.rollout.run_episode`) with the per-motor channels and bus
    power recorded each control step."""
    u = env.unwrapped
    series: dict[str, list] = {k: [] for k in CHANNELS}
    series.update(time=[], bus_power=[], distance_made_good=[])
    source: dict[str, str] = {}
    last: dict[str, Any] = {}

    def on_step(info) -> None:
        readout = None
        for ch in CHANNELS:
            key = INFO_KEYS[ch]
            if key in info:
                val = np.asarray(info[key], dtype=float)
                source[ch] = f"info[{key!r}]"
            else:
                if readout is None:
                    readout = u.sim.motor_readout()
                val = np.asarray(readout[ch], dtype=float)
                source[ch] = "sim.motor_readout()"
            series[ch].append(val.copy())
        series["time"].append(float(info["time"]))
        series["bus_power"].append(float(info["power"]))
        series["distance_made_good"].append(float(info["distance_made_good"]))
        last["energy_regen"] = float(info.get("energy_regen", 0.0))

    ep = run_episode(env, policy, seed, record=False, on_step=on_step)
    out = {k: np.asarray(v) for k, v in series.items()}
    out.update(seed=int(seed), success=ep["success"], ret=ep["return"], energy=ep["energy"],
               energy_regen=last.get("energy_regen", 0.0),
               distance_made_good=ep["distance_made_good"],
               energy_per_metre=ep["energy_per_metre"],
               cost_of_transport=ep["cost_of_transport"], failure=ep["failure"], source=source)
    return out


def _rms(x: np.ndarray, axis=0) -> np.ndarray:
    return np.sqrt(np.mean(np.square(x), axis=axis))


def _episode_summary(ep: dict[str, Any], bank, dt: float) -> dict[str, Any]:
    gear = np.asarray(bank.N, dtype=float)
    wheel_speed = ep["omega_motor"] / gear
    tau, cur, pw = ep["torque"], ep["current"], ep["power"]
    lim = float(bank.params[0].max_continuous_torque)
    dmg = ep["distance_made_good"]
    per_motor = []
    for i in range(tau.shape[1]):
        per_motor.append({
            "motor": i,
            "peak_torque": float(np.max(np.abs(tau[:, i]))),
            "rms_torque": float(_rms(tau[:, i])),
            "peak_current": float(np.max(np.abs(cur[:, i]))),
            "rms_current": float(_rms(cur[:, i])),
            "mean_power": float(np.mean(pw[:, i])),
            "peak_power": float(np.max(pw[:, i])),
            "energy_sampled": float(np.sum(np.maximum(pw[:, i], 0.0)) * dt),
            "peak_wheel_speed": float(np.max(np.abs(wheel_speed[:, i]))),
            "frac_above_current_limit_torque": float(np.mean(np.abs(tau[:, i]) > lim * 0.999)),
        })
    duration = float(ep["time"][-1] - ep["time"][0] + dt) if len(ep["time"]) else 0.0
    epm = ep["energy_per_metre"]  # agents.rollout's: None below its distance floor
    return {
        "seed": ep["seed"], "success": ep["success"], "return": ep["ret"],
        "failure": ep["failure"], "duration": duration, "steps": int(len(ep["time"])),
        "energy": ep["energy"], "energy_regen": ep["energy_regen"],
        "distance_made_good": dmg,
        "energy_per_metre": epm,
        "wh_per_100m": epm / 36.0 if epm is not None else None,
        "cost_of_transport": ep["cost_of_transport"],
        "mean_bus_power": float(np.mean(ep["bus_power"])) if len(ep["bus_power"]) else None,
        "peak_bus_power": float(np.max(ep["bus_power"])) if len(ep["bus_power"]) else None,
        "peak_torque": max(m["peak_torque"] for m in per_motor),
        "rms_torque": float(_rms(tau.reshape(-1))),
        "peak_current": max(m["peak_current"] for m in per_motor),
        "rms_current": float(_rms(cur.reshape(-1))),
        "motors": per_motor,
        "channel_source": ep["source"],
    }


def _plot_timeseries(ep: dict[str, Any], path: Path, title: str) -> None:
    plt = pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(7, 6.5), sharex=True)
    t = ep["time"]
    for i in range(ep["current"].shape[1]):
        axes[0].plot(t, ep["current"][:, i], lw=0.9, label=f"motor {i}")
        axes[1].plot(t, ep["power"][:, i], lw=0.9)
    axes[2].plot(t, ep["bus_power"], color="k", lw=1.0)
    axes[0].set_ylabel("current [A]")
    axes[1].set_ylabel("motor power V·I [W]")
    axes[2].set_ylabel("propulsion bus power\n(drawn, no regen) [W]")
    axes[2].set_xlabel("time [s]")
    axes[0].legend(fontsize=7, ncol=3)
    axes[0].set_title(title, fontsize=9)
    for ax in axes:
        ax.grid(alpha=0.3)
    save_figure(fig, path, dpi=90)


def _plot_operating_points(eps: list[dict[str, Any]], env_ev: dict[str, Any], bank, path: Path,
                           title: str) -> dict[str, Any]:
    plt = pyplot()
    gear = np.asarray(bank.N, dtype=float)
    w = np.concatenate([(e["omega_motor"] / gear).reshape(-1) for e in eps])
    tau = np.concatenate([e["torque"].reshape(-1) for e in eps])
    ws, hi, lo = env_ev["wheel_speed"], env_ev["torque_max"], env_ev["torque_min"]
    xr = (float(ws[0]), float(ws[-1]))
    yr = (float(min(lo.min(), tau.min())) * 1.05, float(max(hi.max(), tau.max())) * 1.05)
    H, xe, ye = np.histogram2d(w, tau, bins=(48, 48), range=(xr, yr))
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    frac = H.T / max(H.sum(), 1)
    m = ax.pcolormesh(xe, ye, np.where(frac > 0, frac, np.nan), cmap="viridis", shading="flat")
    fig.colorbar(m, ax=ax, label="fraction of samples (all motors)")
    ax.plot(ws, hi, "r-", lw=1.2, label="envelope at ±V_max (current-limited)")
    ax.plot(ws, lo, "r-", lw=1.2)
    lim = env_ev["current_limit_torque"]
    ax.axhline(lim, color="orange", ls="--", lw=0.9, label=f"current limit k_t I_max N η = "
                                                            f"{lim:.1f} N m")
    ax.axhline(-lim, color="orange", ls="--", lw=0.9)
    ax.set_xlabel("wheel speed [rad/s]")
    ax.set_ylabel("wheel torque [N m]")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, loc="lower left")
    ax.grid(alpha=0.3)
    save_figure(fig, path, dpi=90)
    return {"wheel_speed_edges": xe, "torque_edges": ye, "counts": H}


def power_report(env_id: str, policy_spec: str, out: str | Path, *, seeds: Sequence[int] = (0,),
                 env_kwargs: dict[str, Any] | None = None, label: str | None = None,
                 vecnormalize: str | None = None) -> dict[str, Any]:
    """Run ``policy_spec`` on ``env_id`` for ``seeds`` and write the report; returns its data."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    env = make_env(env_id, env_kwargs)
    if policy_spec.endswith(".zip"):
        policy = SB3Policy.load(policy_spec, vecnormalize)
    else:
        policy = make_policy(policy_spec, env, seed=int(seeds[0]))
    bank = _motor_bank(env)
    dt = 1.0 / float(env.unwrapped.config["control_rate"])
    eps = [record_episode(env, policy, int(s)) for s in seeds]
    env.close()
    label = label or policy_spec
    summaries = [_episode_summary(e, bank, dt) for e in eps]
    envelope = motor_envelope(bank)
    title = f"{env_id} · {label} · seed {seeds[0]}"
    _plot_timeseries(eps[0], out / "power_timeseries.png", title)
    hist = _plot_operating_points(eps, envelope, bank, out / "operating_points.png",
                                  f"{env_id} · {label} · {len(eps)} episode(s)")
    data = {
        "env_id": env_id, "env_kwargs": env_kwargs or {}, "policy": policy_spec, "label": label,
        "seeds": list(map(int, seeds)), "control_period": dt,
        "rover": env.unwrapped.config["rover"],
        "motor": {**envelope["params"], "stall_torque_wheel": envelope["stall_torque"],
                  "no_load_speed_wheel": envelope["no_load_speed"],
                  "current_limit_torque_wheel": envelope["current_limit_torque"]},
        "envelope": {k: envelope[k] for k in ("wheel_speed", "torque_max", "torque_min")},
        "operating_point_histogram": hist,
        "episodes": summaries,
        "timeseries": [{k: e[k] for k in ("time", "bus_power", *CHANNELS)} for e in eps],
    }
    (out / "power_report.json").write_text(json.dumps(jsonable(data)))
    (out / "power_report.md").write_text(_markdown(data))
    return data


def _markdown(d: dict[str, Any]) -> str:
    m = d["motor"]
    lines = [f"# Power report: {d['env_id']} · {d['label']}", "",
             f"Rover `{d['rover']}`, seeds {d['seeds']}, env kwargs "
             f"`{json.dumps(d['env_kwargs'])}`."
             f" Motor (per driven wheel): k_t {m['k_t']:.4g} N m/A, R {m['R']:.3g} Ω, "
             f"N {m['gear_ratio']:.4g}, η {m['efficiency']:.2f}, V_max {m['V_max']:.3g} V, "
             f"I_max {m['I_max']:.3g} A → at the wheel: current-limit torque "
             f"{m['current_limit_torque_wheel']:.1f} N m, no-load speed "
             f"{m['no_load_speed_wheel']:.2f} rad/s.", "",
             "| seed | success | duration [s] | energy [J] | made good [m] | E/m [J/m] | "
             "Wh/100 m | CoT | mean / peak bus power [W] | peak / RMS torque [N m] | "
             "peak / RMS current [A] |",
             "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for e in d["episodes"]:
        lines.append(
            f"| {e['seed']} | {e['success']} | {e['duration']:.1f} | {e['energy']:.0f} | "
            f"{e['distance_made_good']:.2f} | {_f(e['energy_per_metre'], '{:.0f}')} | "
            f"{_f(e['wh_per_100m'], '{:.1f}')} | {_f(e['cost_of_transport'])} | "
            f"{_f(e['mean_bus_power'], '{:.0f}')} / {_f(e['peak_bus_power'], '{:.0f}')} | "
            f"{e['peak_torque']:.1f} / {e['rms_torque']:.1f} | "
            f"{e['peak_current']:.1f} / {e['rms_current']:.1f} |")
    e0 = d["episodes"][0]
    lines += ["", f"Per motor (seed {e0['seed']}):", "",
              "| motor | peak torque [N m] | RMS torque [N m] | peak current [A] | RMS current [A] "
              "| mean power [W] | peak power [W] | energy (sampled) [J] | peak wheel speed "
              "[rad/s] | time at current limit |",
              "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for mm in e0["motors"]:
        lines.append(
            f"| {mm['motor']} | {mm['peak_torque']:.1f} | {mm['rms_torque']:.1f} | "
            f"{mm['peak_current']:.1f} | {mm['rms_current']:.1f} | {mm['mean_power']:.0f} | "
            f"{mm['peak_power']:.0f} | {mm['energy_sampled']:.0f} | "
            f"{mm['peak_wheel_speed']:.2f} | {mm['frac_above_current_limit_torque']:.0%} |")
    src = ", ".join(f"{k}: {v}" for k, v in e0["channel_source"].items())
    lines += ["", "![time series](power_timeseries.png)",
              "![operating points](operating_points.png)", "",
              f"Channel sources: {src}. Motor series sampled every {d['control_period']:.3g} s "
              "(control period); the episode energy is the simulation's integral at the physics "
              "rate.", ""]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m agents.power_report",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--env", required=True)
    ap.add_argument("--policy", required=True,
                    help="random | open_loop | heuristic:<name> | model.zip")
    ap.add_argument("--vecnormalize", default=None)
    ap.add_argument("--seed", type=int, default=0, help="first seed")
    ap.add_argument("--episodes", type=positive_int, default=1)
    ap.add_argument("--env-kwargs", default="{}", help="JSON dict passed to gymnasium.make")
    ap.add_argument("--label", default=None)
    ap.add_argument("--out", required=True)
    return run(ap, lambda args: _run(ap, args), argv)


def _run(ap: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    seeds = list(range(args.seed, args.seed + args.episodes))
    d = power_report(args.env, args.policy, args.out, seeds=seeds,
                     env_kwargs=json.loads(args.env_kwargs), label=args.label,
                     vecnormalize=args.vecnormalize)
    print(_markdown(d))
    print(f"wrote {args.out}/power_report.{{md,json}}, power_timeseries.png, "
          "operating_points.png", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
