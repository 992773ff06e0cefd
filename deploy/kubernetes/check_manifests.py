"""deploy/kubernetes/check.sh's checks of the rendered manifests: the objects
agree with each other, and fflightd run with the Deployment's container
environment (ports moved to 127.0.0.1) answers the probes as they are
written, takes a job with the token, and drains in time."""

import os
import re
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request

import yaml


def fail(msg):
    print(f"check: FAIL: {msg}", file=sys.stderr)
    sys.exit(1)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def main():
    rendered, fflightd, fflight = sys.argv[1:4]
    with open(rendered, encoding="utf-8") as f:
        docs = [d for d in yaml.safe_load_all(f) if d]
    by_kind = {}
    for d in docs:
        by_kind.setdefault(d["kind"], []).append(d)
    for kind in ("Deployment", "Service", "PodDisruptionBudget", "HorizontalPodAutoscaler"):
        if kind not in by_kind:
            fail(f"no {kind}")
    dep = by_kind["Deployment"][0]
    name = dep["metadata"]["name"]
    labels = dep["spec"]["template"]["metadata"]["labels"]
    if dep["spec"]["selector"]["matchLabels"].items() - labels.items():
        fail("the Deployment's selector does not select its own pods")

    # Services, the PDB and the HPA point at the Deployment and its pods.
    services = by_kind["Service"]
    if not any(s["spec"].get("clusterIP") == "None" for s in services):
        fail("no headless Service (the client spreads over the pods' addresses)")
    if not any(s["spec"].get("type", "ClusterIP") == "ClusterIP" and s["spec"].get("clusterIP") != "None"
               for s in services):
        fail("no ClusterIP Service")
    spec = dep["spec"]["template"]["spec"]
    container = spec["containers"][0]
    port_names = {p["name"]: p["containerPort"] for p in container["ports"]}
    for s in services:
        if s["spec"]["selector"].items() - labels.items():
            fail(f"Service {s['metadata']['name']} selects no pod of the Deployment")
        for p in s["spec"]["ports"]:
            if p["targetPort"] not in port_names:
                fail(f"Service {s['metadata']['name']} targets port {p['targetPort']}, not one the container names")
    pdb = by_kind["PodDisruptionBudget"][0]
    if pdb["spec"]["selector"]["matchLabels"].items() - labels.items():
        fail("the PodDisruptionBudget selects no pod of the Deployment")
    hpa = by_kind["HorizontalPodAutoscaler"][0]
    if hpa["spec"]["scaleTargetRef"]["name"] != name:
        fail("the HorizontalPodAutoscaler scales another Deployment")

    # The container's environment, its ports as the env says them.
    env = {e["name"]: e["value"] for e in container.get("env", []) if "value" in e}
    listen_port = int(env["FFLIGHT_LISTEN"].rsplit(":", 1)[1])
    metrics_port = int(env["FFLIGHT_METRICS_LISTEN"].rsplit(":", 1)[1])
    if port_names.get("jobs") != listen_port or port_names.get("metrics") != metrics_port:
        fail(f"the container's ports {port_names} are not FFLIGHT_LISTEN's and FFLIGHT_METRICS_LISTEN's")
    probes = {k: container[k] for k in ("startupProbe", "livenessProbe", "readinessProbe") if k in container}
    if len(probes) != 3:
        fail(f"probes: {sorted(probes)}, want startup, liveness and readiness")
    for k, p in probes.items():
        if port_names.get(p["httpGet"]["port"], p["httpGet"]["port"]) != metrics_port:
            fail(f"{k} is not on the metrics port")

    # The drain fits: preStop pause + --grace-period < terminationGracePeriodSeconds.
    grace = env.get("FFLIGHT_GRACE_PERIOD", "30s")
    m = re.fullmatch(r"(\d+)s", grace)
    if not m:
        fail(f"FFLIGHT_GRACE_PERIOD {grace!r}: write it in whole seconds")
    pre_stop = container.get("lifecycle", {}).get("preStop", {}).get("exec", {}).get("command", [])
    pause = int(pre_stop[1]) if len(pre_stop) == 2 and pre_stop[0] == "sleep" else 0
    budget = int(spec["terminationGracePeriodSeconds"])
    if pause + int(m.group(1)) >= budget:
        fail(f"preStop {pause} s + grace period {grace} do not fit in terminationGracePeriodSeconds {budget}")

    # fflightd as the container would run it, on 127.0.0.1.
    token_mount = next(v for v in container["volumeMounts"] if env["FFLIGHT_TOKEN_FILE"].startswith(v["mountPath"]))
    volume = next(v for v in spec["volumes"] if v["name"] == token_mount["name"])
    mode = int(volume["secret"].get("defaultMode", 0o644))
    with tempfile.TemporaryDirectory() as tmp:
        token = os.path.join(tmp, "token")
        with open(token, "w", encoding="utf-8") as f:
            f.write("k8s-check-token-0123456789\n")
        os.chmod(token, mode)
        metrics = free_port()
        run_env = dict(os.environ, **env)
        run_env.update(FFLIGHT_LISTEN="127.0.0.1:0", FFLIGHT_METRICS_LISTEN=f"127.0.0.1:{metrics}",
                       FFLIGHT_TOKEN_FILE=token)
        out = open(os.path.join(tmp, "out"), "w+", encoding="utf-8")
        err = open(os.path.join(tmp, "err"), "w+", encoding="utf-8")
        server = subprocess.Popen([fflightd], env=run_env, stdout=out, stderr=err)
        try:
            check_probes(probes, metrics, server, err)
            out.seek(0)
            address = re.search(r"listening on (\S+)", out.read()).group(1)
            r = subprocess.run([fflight, "light", "--server", address, "--token-file", token, "-o",
                                os.path.join(tmp, "lit.ply")], capture_output=True, text=True, timeout=300)
            if r.returncode != 0:
                fail(f"fflight light with the token: {r.returncode}: {r.stderr}")
            print("check: a job with the Secret's token was lit", file=sys.stderr)
            t0 = time.monotonic()
            server.send_signal(signal.SIGTERM)
            status = server.wait(timeout=budget)
            took = time.monotonic() - t0
            if status != 0:
                fail(f"fflightd exited {status} after SIGTERM")
            print(f"check: drained and exited in {took:.1f} s (budget {budget - pause} s after preStop)",
                  file=sys.stderr)
        except subprocess.TimeoutExpired:
            fail("fflightd did not exit within terminationGracePeriodSeconds of SIGTERM")
        finally:
            if server.poll() is None:
                server.kill()
                server.wait()
    print("check: deploy/kubernetes passed", file=sys.stderr)


def get(port, path):
    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}{path}", timeout=3) as r:
            return r.status
    except urllib.error.HTTPError as e:
        return e.code
    except OSError:
        return None


def check_probes(probes, port, server, err):
    """The startup probe within its failureThreshold x periodSeconds, then readiness and liveness."""
    start = probes["startupProbe"]
    deadline = time.monotonic() + start["failureThreshold"] * start.get("periodSeconds", 10)
    while get(port, start["httpGet"]["path"]) != 200:
        if server.poll() is not None:
            err.seek(0)
            fail(f"fflightd exited {server.returncode}: {err.read()}")
        if time.monotonic() > deadline:
            fail("the startup probe never passed")
        time.sleep(start.get("periodSeconds", 10) / 4)
    ready = probes["readinessProbe"]
    deadline = time.monotonic() + start["failureThreshold"] * start.get("periodSeconds", 10)
    while get(port, ready["httpGet"]["path"]) != 200:
        if time.monotonic() > deadline:
            fail("the readiness probe never passed")
        time.sleep(0.2)
    live = probes["livenessProbe"]
    if get(port, live["httpGet"]["path"]) != 200:
        fail("the liveness probe fails on a ready server")
    print("check: startup, readiness and liveness probes answered 200", file=sys.stderr)


if __name__ == "__main__":
    main()
