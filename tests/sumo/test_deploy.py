"""docker/ and docs/: what can be checked without a container engine or a cluster (docker/check.sh
builds and runs the images with podman; these checks keep the files and the code in step).

- every YAML file parses; the Dockerfiles' COPY sources exist; base images are pinned;
- every `platoon serve` flag and PLATOON_* variable, every bridge command and flag named in
  docker/, docs/grpc.md exists (checked against the real `--help`);
- compose services, Kubernetes manifests and Dockerfiles agree (images, ports, probe ports and
  service names, volumes, secrets, the Job's shard count);
- the real server starts (or refuses to) with exactly the environment the image, compose and the
  Deployment give it, and answers the gRPC health check the probes ask for;
- the replay Job's shell script runs as written against a real server and its shards partition
  the replay set;
- docs/examples/python_client.py runs against a real server (with and without a token) and is
  the code shown in docs/grpc.md.
"""

from __future__ import annotations

import functools
import os
import re
import selectors
import shlex
import subprocess
import sys
import tempfile
import time
import unittest
import urllib.request
from pathlib import Path

import yaml

import support

REPO = support.REPO
DOCKER = REPO / "docker"
K8S = DOCKER / "k8s"
DOCKERFILES = [DOCKER / "server.Dockerfile", DOCKER / "sumo.Dockerfile"]
COMPOSE = DOCKER / "compose.yaml"
YAMLS = [COMPOSE, K8S / "server.yaml", K8S / "replay-job.yaml", K8S / "sweep-job.yaml",
         K8S / "volumes.yaml"]
CHECK = DOCKER / "check.sh"
TEXTS = [*DOCKERFILES, *YAMLS, DOCKER / "README.md", REPO / "docs" / "grpc.md", CHECK]
CLIENT = REPO / "docs" / "examples" / "python_client.py"
TOKEN = "test-token-0123456789abcdef"
HEALTH_SERVICE = "platoon.v1.CarFollowing"


def logical_lines(text: str) -> list[str]:
    """Lines with shell/Dockerfile backslash continuations joined."""
    return re.sub(r"\\\n\s*", " ", text).splitlines()


def dockerfile(path: Path) -> list[tuple[str, str]]:
    """(INSTRUCTION, rest) of a Dockerfile, comments dropped, continuations joined."""
    out = []
    for line in logical_lines(path.read_text()):
        s = line.strip()
        if s and not s.startswith("#"):
            ins, _, rest = s.partition(" ")
            out.append((ins.upper(), rest.strip()))
    return out


def dockerfile_args(path: Path) -> dict[str, str]:
    """The defaults of the ARGs declared before the first FROM (the base images)."""
    out = {}
    for ins, rest in dockerfile(path):
        if ins == "FROM":
            break
        if ins == "ARG":
            k, _, v = rest.partition("=")
            out[k] = v
    return out


def dockerfile_env(path: Path) -> dict[str, str]:
    env = {}
    for ins, rest in dockerfile(path):
        if ins == "ENV":
            for tok in shlex.split(rest):
                k, _, v = tok.partition("=")
                env[k] = v
    return env


def load_all(path: Path) -> list[dict]:
    return [d for d in yaml.safe_load_all(path.read_text()) if d is not None]


def k8s(kind: str, path: Path) -> dict:
    [d] = [d for d in load_all(path) if d["kind"] == kind]
    return d


def port_of(addr: str) -> int:
    return int(addr.rsplit(":", 1)[1])


@functools.lru_cache(maxsize=None)
def serve_help() -> str:
    p = subprocess.run([str(support.binary()), "serve", "--help"], capture_output=True,
                       text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    return p.stdout


@functools.lru_cache(maxsize=None)
def bridge_help(cmd: str) -> str:
    p = support.run_bridge(cmd, "--help", timeout=60)
    if p.returncode != 0:
        raise AssertionError(f"`python3 -m platoon_bridge {cmd} --help` failed: {p.stderr}")
    return p.stdout


def debian_python_path() -> str:
    """A PATH whose `python3` is this interpreter (Debian's, as in the SUMO image)."""
    d = Path(support.tmpdir("debpy"))
    link = d / "python3"
    if not link.exists():
        link.symlink_to(sys.executable)
    return f"{d}{os.pathsep}{os.environ.get('PATH', '')}"


class Server:
    """`platoon serve` with a given environment; `.address`, or `.rc`/`.stderr` if it refused."""

    def __init__(self, env: dict[str, str], args: list[str] = (), cwd: Path | None = None,
                 timeout: float = 60):
        full = {k: v for k, v in os.environ.items() if not k.startswith("PLATOON_")}
        full.update(env)
        full.setdefault("PLATOON_LOG", "warn")
        self.errf = tempfile.TemporaryFile(mode="w+")
        self.proc = subprocess.Popen([str(support.binary()), "serve", *args],
                                     cwd=cwd or tempfile.gettempdir(), env=full,
                                     stdout=subprocess.PIPE, stderr=self.errf, text=True)
        self.address = self.metrics = None
        sel = selectors.DefaultSelector()
        sel.register(self.proc.stdout, selectors.EVENT_READ)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and sel.select(timeout=deadline - time.monotonic()):
            line = self.proc.stdout.readline()
            if not line:
                break
            m = re.match(r"^listening grpc=(\S+) metrics=(\S+)", line)
            if m:
                self.address, self.metrics = m.group(1), m.group(2)
                break
        if self.address is None:
            try:
                self.rc = self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
                self.rc = None
        self.errf.seek(0)
        self.stderr = self.errf.read()
        if self.address is None:
            self.stop()

    def local(self) -> str:
        """The gRPC address to dial (0.0.0.0 -> 127.0.0.1)."""
        return self.address.replace("0.0.0.0", "127.0.0.1")

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.proc.stdout.close()
        self.errf.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()


def health(address: str, service: str) -> int:
    """grpc.health.v1.Health/Check, encoded by hand (no health stubs in Debian): the status
    (1 = SERVING)."""
    import grpc
    raw = service.encode()
    req = (b"\x0a" + bytes([len(raw)]) + raw) if raw else b""
    with grpc.insecure_channel(address) as ch:
        call = ch.unary_unary("/grpc.health.v1.Health/Check",
                              request_serializer=lambda b: b, response_deserializer=lambda b: b)
        resp = call(req, timeout=10)
    return resp[1] if resp[:1] == b"\x08" else 0  # field 1 varint; absent = UNKNOWN (0)


class Files(unittest.TestCase):
    def test_yaml_parses(self):
        for f in YAMLS:
            with self.subTest(f.name):
                docs = load_all(f)
                self.assertTrue(docs, f"{f}: empty")
                for d in docs:
                    self.assertIsInstance(d, dict)

    def test_dockerfile_copy_sources_exist_and_bases_pinned(self):
        check = CHECK.read_text()
        for f in DOCKERFILES:
            stages = set()
            args = dockerfile_args(f)
            for ins, rest in dockerfile(f):
                if ins == "FROM":
                    toks = rest.split()
                    image = re.sub(r"\$\{(\w+)\}", lambda m: args[m.group(1)], toks[0])
                    if image not in stages:
                        self.assertRegex(image, r":[0-9A-Za-z][\w.-]*$", f"{f.name}: {image} unpinned")
                        self.assertNotIn(":latest", image)
                    if len(toks) == 3 and toks[1].upper() == "AS":
                        stages.add(toks[2])
                if ins == "COPY":
                    toks = [t for t in rest.split() if not t.startswith("--")]
                    frm = re.search(r"--from=(\S+)", rest)
                    if frm:
                        src = frm.group(1)
                        self.assertTrue(src in stages or ":" in src, f"{f.name}: --from={src}")
                        continue
                    for src in toks[:-1]:
                        with self.subTest(f=f.name, src=src):
                            if src.startswith("docker/dist/"):
                                # Built outside (not in git): check.sh puts it there.
                                self.assertIn(src, check, f"{f.name}: COPY {src}: nothing makes it")
                            else:
                                self.assertTrue((REPO / src).exists(), f"{f.name}: COPY {src}: missing")
            ignore = (f.with_name(f.name + ".dockerignore")).read_text().split()
            for ins, rest in dockerfile(f):
                if ins == "COPY" and "--from" not in rest:
                    for src in rest.split()[:-1]:
                        self.assertNotIn(src.rstrip("/"), ignore, f"{f.name}: {src} is ignored")
            # check.sh builds each Dockerfile with its own ignore file.
            self.assertIn('--ignorefile "$file.dockerignore"', check)

    def test_server_dockerfile_shape(self):
        instr = dockerfile(DOCKER / "server.Dockerfile")
        runs = " ".join(r for i, r in instr if i == "RUN")
        self.assertIn("cargo build --release --locked --bin platoon", runs)
        self.assertIn("platoon", (REPO / "crates/cli/Cargo.toml").read_text())
        users = [r for i, r in instr if i == "USER"]
        self.assertTrue(users and not users[-1].startswith(("0", "root")), users)
        # Its own health check (no downloaded probe), asking where PLATOON_LISTEN says.
        [hc] = [r for i, r in instr if i == "HEALTHCHECK"]
        self.assertEqual(yaml.safe_load(hc[hc.index("CMD") + 3:])[:2], ["/usr/local/bin/platoon", "health"])
        self.assertNotIn("--addr", hc)
        # Both binary sources: built inside (the default, last stage) or prebuilt (check.sh).
        froms = [r.split() for i, r in instr if i == "FROM"]
        self.assertEqual([f[-1] for f in froms][-2:], ["prebuilt", "server"])
        self.assertIn("--target prebuilt", CHECK.read_text())
        entry = [r for i, r in instr if i == "ENTRYPOINT"][-1]
        self.assertEqual(yaml.safe_load(entry), ["/usr/local/bin/platoon", "serve"])
        env = dockerfile_env(DOCKER / "server.Dockerfile")
        # The shipped models are copied where PLATOON_MODELS_DIR points.
        self.assertIn(f"COPY models {env['PLATOON_MODELS_DIR']}", [f"{i} {r}" for i, r in instr])
        # The secure default: neither a token nor the opt-out baked into the image.
        self.assertNotIn("PLATOON_TOKEN", env)
        self.assertNotIn("PLATOON_ALLOW_UNAUTHENTICATED", env)

    def test_sumo_dockerfile_shape(self):
        instr = dockerfile(DOCKER / "sumo.Dockerfile")
        runs = " ".join(r for i, r in instr if i == "RUN")
        for pkg in ("sumo", "sumo-tools", "python3-grpcio", "python3-protobuf",
                    "protobuf-compiler", "protobuf-compiler-grpc", "python3-matplotlib"):
            self.assertRegex(runs, rf"(^|\s){re.escape(pkg)}(\s|$)")
        users = [r for i, r in instr if i == "USER"]
        self.assertTrue(users and not users[-1].startswith(("0", "root")), users)
        entry = yaml.safe_load([r for i, r in instr if i == "ENTRYPOINT"][-1])
        self.assertEqual(entry, ["python3", "-m", "platoon_bridge"])
        env = dockerfile_env(DOCKER / "sumo.Dockerfile")
        workdir = [r for i, r in instr if i == "WORKDIR"][0]
        # PYTHONPATH is the copied sumo_scenarios/, proto/ beside it (where stubs.py looks).
        self.assertEqual(env["PYTHONPATH"], f"{workdir}/sumo_scenarios")
        copies = {r.split()[-1].rstrip("/") for i, r in instr if i == "COPY"}
        self.assertLessEqual({"./proto", "./sumo_scenarios"}, copies)
        # The `platoon` binary (the replay asks it for the windows) and the models come from
        # the server image, the one compose builds; the models where PLATOON_MODELS_DIR says.
        args = dockerfile_args(DOCKER / "sumo.Dockerfile")
        self.assertEqual(args["SERVER_IMAGE"], load_all(COMPOSE)[0]["services"]["server"]["image"])
        self.assertIn("COPY --from=platoon /usr/local/bin/platoon /usr/local/bin/platoon",
                      [f"{i} {r}" for i, r in instr])
        self.assertIn(f"COPY --from=platoon {env['PLATOON_MODELS_DIR']} {env['PLATOON_MODELS_DIR']}",
                      [f"{i} {r}" for i, r in instr])

    def test_serve_flags_and_env_exist(self):
        text = serve_help()
        flags = set()
        for f in TEXTS:
            for line in logical_lines(f.read_text()):
                for m in re.finditer(r"platoon serve\b(.*)", line):
                    flags |= set(re.findall(r"(?<![\w-])(--[a-z][a-z0-9-]*)", m.group(1)))
        self.assertIn("--model", flags)
        for fl in sorted(flags):
            with self.subTest(flag=fl):
                self.assertRegex(text, rf"(?m)^\s+{re.escape(fl)}\b", f"`platoon serve {fl}`")
        # Every PLATOON_* variable: a serve flag's env, or read by the code (models dir, data).
        sources = "".join(p.read_text() for p in
                          [*REPO.glob("crates/*/src/**/*.rs"),
                           *REPO.glob("sumo_scenarios/platoon_bridge/*.py")])
        shell = "".join(p.read_text() for p in REPO.glob("scripts/*.sh"))
        for f in [*TEXTS, CLIENT]:
            for var in sorted(set(re.findall(r"\bPLATOON_[A-Z_]+\b", f.read_text()))):
                with self.subTest(file=f.name, var=var):
                    self.assertTrue(f"[env: {var}" in text or f'"{var}"' in sources
                                    or re.search(rf"\$\{{?{var}\b", shell),
                                    f"{f.name}: {var} is read by nothing")

    def bridge_invocations(self) -> list[tuple[str, str, list[str]]]:
        """(file, command, flags) of every bridge command line named in the files."""
        out = []
        pat = re.compile(r"(?:-m platoon_bridge|docker run .*platoon-sumo:\S+|run --rm sumo)"
                         r"\s+([a-z][a-z-]*)(.*)")
        for f in TEXTS:
            for line in logical_lines(f.read_text()):
                for m in pat.finditer(line):
                    out.append((f.name, m.group(1),
                                re.findall(r"(?<![\w-])(--[a-z][a-z0-9-]*)", m.group(2))))
        sumo = load_all(COMPOSE)[0]["services"]["sumo"]
        out.append(("compose.yaml", sumo["command"][0],
                    [t for t in sumo["command"][1:] if t.startswith("--")]))
        return out

    def test_bridge_commands_and_flags_exist(self):
        inv = self.bridge_invocations()
        cmds = {c for _, c, _ in inv}
        self.assertLessEqual({"replay", "scenario", "stubs"}, cmds)
        for f, cmd, flags in inv:
            text = bridge_help(cmd)
            for fl in flags:
                with self.subTest(file=f, cmd=cmd, flag=fl):
                    self.assertRegex(text, rf"(?<![\w-]){re.escape(fl)}(?![\w-])",
                                     f"{f}: `platoon_bridge {cmd} {fl}` does not exist")

    def test_compose_services(self):
        c = load_all(COMPOSE)[0]
        s = c["services"]
        self.assertLessEqual({"server", "sumo"}, set(s))
        for name, df in (("server", "server.Dockerfile"), ("sumo", "sumo.Dockerfile")):
            b = s[name]["build"]
            self.assertEqual((COMPOSE.parent / b["context"]).resolve(), REPO)
            self.assertEqual((REPO / b["dockerfile"]).resolve(), (DOCKER / df).resolve())
            self.assertTrue(s[name]["image"])
        self.assertEqual(s["sumo"]["depends_on"]["server"]["condition"], "service_healthy")
        # The health check is the image's own: `platoon health`, where PLATOON_LISTEN says.
        test = s["server"]["healthcheck"]["test"]
        self.assertEqual(test[0], "CMD")
        self.assertEqual(test[1:3], ["/usr/local/bin/platoon", "health"])
        self.assertNotIn("--addr", test)
        env = dockerfile_env(DOCKER / "server.Dockerfile")
        # The scenario talks to the service `server` on its gRPC port, writes into the volume.
        cmd = s["sumo"]["command"]
        server_addr = cmd[cmd.index("--server") + 1]
        self.assertEqual(server_addr, f"server:{port_of(env['PLATOON_LISTEN'])}")
        out = cmd[cmd.index("--out") + 1]
        vols = [v.split(":") for v in s["sumo"]["volumes"]]
        self.assertTrue(any(out.startswith(target) and vol in c["volumes"] for vol, target in vols))
        self.assertIn('VOLUME ["/out"]', [f"{i} {r}" for i, r in dockerfile(DOCKER / "sumo.Dockerfile")])
        # No published port on the unauthenticated demo, and its network is internal.
        self.assertNotIn("ports", s["server"])
        self.assertEqual(s["server"]["environment"]["PLATOON_ALLOW_UNAUTHENTICATED"], "true")
        for net in s["server"]["networks"]:
            self.assertTrue(c["networks"][net]["internal"])

    def test_ports_agree(self):
        env = dockerfile_env(DOCKER / "server.Dockerfile")
        grpc_port, metrics_port = port_of(env["PLATOON_LISTEN"]), port_of(env["PLATOON_METRICS_LISTEN"])
        instr = dockerfile(DOCKER / "server.Dockerfile")
        exposed = {int(p) for i, r in instr if i == "EXPOSE" for p in r.split()}
        self.assertEqual(exposed, {grpc_port, metrics_port})

        dep = k8s("Deployment", K8S / "server.yaml")
        svc = k8s("Service", K8S / "server.yaml")
        [ctr] = dep["spec"]["template"]["spec"]["containers"]
        ports = {p["name"]: p["containerPort"] for p in ctr["ports"]}
        self.assertEqual(ports, {"grpc": grpc_port, "metrics": metrics_port})
        for probe in ("readinessProbe", "livenessProbe"):
            self.assertEqual(ctr[probe]["grpc"]["port"], grpc_port, probe)
        self.assertEqual(ctr["readinessProbe"]["grpc"]["service"], HEALTH_SERVICE)
        for p in svc["spec"]["ports"]:
            self.assertIn(p["targetPort"], ports)
        self.assertEqual(svc["spec"]["selector"], dep["spec"]["selector"]["matchLabels"])
        self.assertLessEqual(svc["spec"]["selector"].items(),
                             dep["spec"]["template"]["metadata"]["labels"].items())
        self.assertEqual(svc["spec"]["sessionAffinity"], "ClientIP")
        annotations = dep["spec"]["template"]["metadata"]["annotations"]
        self.assertEqual(int(annotations["prometheus.io/port"]), metrics_port)
        # Draining (PLATOON_DRAIN_DEADLINE, default 10 s) fits in the grace period.
        self.assertGreater(dep["spec"]["template"]["spec"]["terminationGracePeriodSeconds"], 10)

    def test_k8s_images_and_job(self):
        images = {s["image"] for s in load_all(COMPOSE)[0]["services"].values()}
        dep = k8s("Deployment", K8S / "server.yaml")
        svc = k8s("Service", K8S / "server.yaml")
        job = k8s("Job", K8S / "replay-job.yaml")
        [sctr] = dep["spec"]["template"]["spec"]["containers"]
        [jctr] = job["spec"]["template"]["spec"]["containers"]
        compose = load_all(COMPOSE)[0]["services"]
        self.assertEqual(sctr["image"], compose["server"]["image"])
        self.assertEqual(jctr["image"], compose["sumo"]["image"])
        self.assertLessEqual({sctr["image"], jctr["image"]}, images)
        spec = job["spec"]
        self.assertEqual(spec["completionMode"], "Indexed")
        env = {e["name"]: e for e in jctr["env"]}
        self.assertEqual(int(env["SHARDS"]["value"]), spec["completions"])
        host, port = env["SERVER_ADDR"]["value"].rsplit(":", 1)
        self.assertEqual(host, svc["metadata"]["name"])
        self.assertIn(int(port), [p["port"] for p in svc["spec"]["ports"] if p["name"] == "grpc"])
        # The same token secret on both sides.
        senv = {e["name"]: e for e in sctr["env"]}
        self.assertEqual(env["PLATOON_TOKEN"]["valueFrom"], senv["PLATOON_TOKEN"]["valueFrom"])
        # Mounts: data where PLATOON_DATA_DIR says, outputs where OUT_DIR says, claims defined.
        mounts = {m["mountPath"]: m["name"] for m in jctr["volumeMounts"]}
        self.assertIn(env["PLATOON_DATA_DIR"]["value"], mounts)
        self.assertIn(env["OUT_DIR"]["value"], mounts)
        claims = {d["metadata"]["name"] for d in load_all(K8S / "volumes.yaml")
                  if d["kind"] == "PersistentVolumeClaim"}
        for v in spec["template"]["spec"]["volumes"]:
            self.assertIn(v["persistentVolumeClaim"]["claimName"], claims)
        self.assertEqual(jctr["command"][0], "/bin/sh")

    def test_suite_and_sweep_jobs(self):
        """One unit per index: completions = UNITS = the number of units the bridge lists; the
        same image, server, token and claims as the replay Job."""
        replay = k8s("Job", K8S / "replay-job.yaml")["spec"]["template"]["spec"]["containers"][0]
        renv = {e["name"]: e for e in replay["env"]}
        claims = {d["metadata"]["name"] for d in load_all(K8S / "volumes.yaml")}
        jobs = {d["metadata"]["name"]: d for d in load_all(K8S / "sweep-job.yaml")}
        self.assertEqual(set(jobs), {"platoon-suite", "platoon-sweep"})
        p = support.run_bridge("suite", "--list", "--out", str(support.tmpdir("suite-list")),
                               timeout=120)
        self.assertEqual(p.returncode, 0, p.stderr)
        listed = int(re.search(r"^(\d+) units", p.stdout, re.M).group(1))
        p = subprocess.run(["bash", str(REPO / "scripts/sweep_generated.sh"),
                            str(support.tmpdir("sweep-list")), "--list"],
                           capture_output=True, text=True, timeout=60)
        self.assertEqual(p.returncode, 0, p.stderr)
        sweep_units = int(re.search(r"^(\d+) units", p.stdout, re.M).group(1))
        for name, units in (("platoon-suite", listed), ("platoon-sweep", sweep_units)):
            with self.subTest(job=name):
                spec = jobs[name]["spec"]
                self.assertEqual(spec["completionMode"], "Indexed")
                [ctr] = spec["template"]["spec"]["containers"]
                env = {e["name"]: e for e in ctr["env"]}
                self.assertEqual(int(env["UNITS"]["value"]), spec["completions"])
                self.assertEqual(spec["completions"], units)
                self.assertEqual(ctr["image"], replay["image"])
                self.assertEqual(env["PLATOON_TOKEN"]["valueFrom"], renv["PLATOON_TOKEN"]["valueFrom"])
                server = env.get("SERVER_ADDR", env.get("PLATOON_SERVER"))["value"]
                self.assertEqual(server, renv["SERVER_ADDR"]["value"])
                self.assertTrue(env["OUT_DIR"]["value"].startswith("/out/"))
                for v in spec["template"]["spec"]["volumes"]:
                    self.assertIn(v["persistentVolumeClaim"]["claimName"], claims)
                self.assertIn('--of "$UNITS"', ctr["args"][0])
                self.assertEqual(spec["template"]["spec"]["securityContext"]["runAsUser"], 10001)


class RealServer(unittest.TestCase):
    """The server under the environments the files give it (the binary stands in for the image)."""

    def image_env(self) -> dict[str, str]:
        env = dockerfile_env(DOCKER / "server.Dockerfile")
        # The image's paths and ports, on this machine: the repo's models, any free ports.
        env["PLATOON_MODELS_DIR"] = str(REPO / "models")
        for k in ("PLATOON_LISTEN", "PLATOON_METRICS_LISTEN"):
            env[k] = env[k].rsplit(":", 1)[0] + ":0"
        return env

    def test_image_env_without_token_refuses(self):
        s = Server(self.image_env())
        self.assertIsNone(s.address, "the bare image must not serve 0.0.0.0 unauthenticated")
        self.assertNotEqual(s.rc, 0)
        self.assertIn("PLATOON_TOKEN", s.stderr)

    def check_serving(self, s: Server) -> None:
        self.assertIsNotNone(s.address, s.stderr)
        self.assertTrue(s.address.startswith("0.0.0.0:"), s.address)
        for service in ("", HEALTH_SERVICE):
            self.assertEqual(health(s.local(), service), 1, f"health {service!r}")
        # The image's HEALTHCHECK command as written, under the image's environment with the
        # port this server got: `platoon health` finds the server through PLATOON_LISTEN.
        [hc] = [r for i, r in dockerfile(DOCKER / "server.Dockerfile") if i == "HEALTHCHECK"]
        cmd = yaml.safe_load(hc[hc.index("CMD") + 3:])
        env = {k: v for k, v in os.environ.items() if not k.startswith("PLATOON_")}
        env["PLATOON_LISTEN"] = s.address
        p = subprocess.run([str(support.binary()), *cmd[1:]], capture_output=True, text=True,
                           env=env, timeout=60)
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        self.assertTrue(p.stdout.startswith(f"SERVING {HEALTH_SERVICE}"), p.stdout)
        self.assertTrue(s.metrics.startswith("0.0.0.0:"), s.metrics)
        url = f"http://{s.metrics.replace('0.0.0.0', '127.0.0.1')}/metrics"
        with urllib.request.urlopen(url, timeout=10) as r:
            self.assertEqual(r.status, 200)

    def test_compose_env_serves(self):
        env = self.image_env()
        env.update(load_all(COMPOSE)[0]["services"]["server"]["environment"])
        with Server(env) as s:
            self.check_serving(s)

    def test_k8s_env_serves_with_token(self):
        env = self.image_env()
        [ctr] = k8s("Deployment", K8S / "server.yaml")["spec"]["template"]["spec"]["containers"]
        for e in ctr["env"]:
            env[e["name"]] = TOKEN if "valueFrom" in e else e["value"]
        with Server(env) as s:
            self.check_serving(s)
            # Without the token the service refuses; the example client passes it.
            p = subprocess.run([sys.executable, str(CLIENT), "--server", s.local()],
                               capture_output=True, text=True, timeout=120,
                               env={k: v for k, v in os.environ.items() if k != "PLATOON_TOKEN"})
            self.assertEqual(p.returncode, 1, p.stdout + p.stderr)
            self.assertIn("UNAUTHENTICATED", p.stderr)
            p = subprocess.run([sys.executable, str(CLIENT), "--server", s.local()],
                               capture_output=True, text=True, timeout=120,
                               env=dict(os.environ, PLATOON_TOKEN=TOKEN))
            self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
            self.assertIn("closed: 10 steps", p.stdout)


class BridgeToken(unittest.TestCase):
    def test_bridge_reads_the_token_from_the_environment(self):
        """A Job passes the token in the environment; the bridge's --token defaults to it."""
        with Server({"PLATOON_TOKEN": TOKEN}, ["--listen", "127.0.0.1:0", "--metrics-listen",
                                               "off", "--model", "idm"], cwd=REPO) as s:
            self.assertIsNotNone(s.address, s.stderr)
            args = ("scenario", "--server", s.address, "--config", "ring", "--end", "5")
            p = support.run_bridge(*args, "--out", str(support.tmpdir("token-env")),
                                   env_extra={"PLATOON_TOKEN": TOKEN}, timeout=300)
            self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
            p = support.run_bridge(*args, "--out", str(support.tmpdir("token-none")),
                                   env_extra={"PLATOON_TOKEN": ""}, timeout=300)
            self.assertEqual(p.returncode, 5, p.stdout + p.stderr)
            self.assertIn("UNAUTHENTICATED", p.stdout + p.stderr)


class ExampleClient(unittest.TestCase):
    def test_runs_against_idm_and_int_lstm(self):
        for model in ("idm", "int-lstm"):
            with self.subTest(model=model), Server({}, ["--listen", "127.0.0.1:0",
                                                        "--metrics-listen", "off",
                                                        "--model", model], cwd=REPO) as s:
                self.assertIsNotNone(s.address, s.stderr)
                p = subprocess.run([sys.executable, str(CLIENT), "--server", s.address],
                                   capture_output=True, text=True, timeout=120)
                self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
                out = p.stdout
                self.assertIn(f"model {model} ", out)
                self.assertIn("refused as expected: INVALID_ARGUMENT: speed_mps[0]", out)
                self.assertIn("retried, same answer: True", out)
                self.assertIn("step 9: new 0 ended 1", out)
                self.assertIn("out of order: FAILED_PRECONDITION", out)
                self.assertIn("closed: 10 steps, 2 vehicles held", out)

    def test_unreachable_server_exits_3(self):
        import socket
        with socket.socket() as sk:
            sk.bind(("127.0.0.1", 0))
            port = sk.getsockname()[1]
        p = subprocess.run([sys.executable, str(CLIENT), "--server", f"127.0.0.1:{port}"],
                           capture_output=True, text=True, timeout=60)
        self.assertEqual(p.returncode, 3, p.stdout + p.stderr)

    def test_docs_show_the_file(self):
        doc = (REPO / "docs" / "grpc.md").read_text()
        self.assertIn("```python\n" + CLIENT.read_text() + "```", doc)


class ReplayJob(unittest.TestCase):
    def script(self) -> str:
        [ctr] = k8s("Job", K8S / "replay-job.yaml")["spec"]["template"]["spec"]["containers"]
        return ctr["args"][0]

    def env(self, **kw) -> dict[str, str]:
        return dict(os.environ, PATH=debian_python_path(), PYTHONPATH=str(support.SCEN),
                    PLATOON_DATA_DIR=str(support.data_dir()), **kw)

    def test_shards_partition_the_replay_set(self):
        snippet = re.search(r"<<'EOF'\n(.*?)\nEOF\n", self.script(), re.S).group(1)
        from platoon_bridge import data
        everything = [w.id for w in data.load_eval_windows(support.data_dir(), "i80-lane2")]
        shards = []
        for k in range(3):
            p = subprocess.run([sys.executable, "-c", snippet], capture_output=True, text=True,
                               timeout=120, env=self.env(SHARDS="3", JOB_COMPLETION_INDEX=str(k)))
            self.assertEqual(p.returncode, 0, p.stderr)
            shards.append([s for s in p.stdout.strip().split(",") if s])
        self.assertEqual(sorted(sum(shards, [])), sorted(everything))
        self.assertEqual(len(set(sum(shards, []))), len(everything))

    def test_script_runs_one_shard_against_a_token_server(self):
        out = support.tmpdir("replay-job")
        with Server({"PLATOON_TOKEN": TOKEN}, ["--listen", "127.0.0.1:0",
                                               "--metrics-listen", "off", "--model", "int-lstm"],
                    cwd=REPO) as s:
            self.assertIsNotNone(s.address, s.stderr)
            p = subprocess.run(["/bin/sh", "-ec", self.script()], capture_output=True, text=True,
                               timeout=600, cwd=out,
                               env=self.env(SHARDS="16", JOB_COMPLETION_INDEX="3",
                                            SERVER_ADDR=s.address, OUT_DIR=str(out),
                                            PLATOON_TOKEN=TOKEN))
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        import json
        m = json.loads((out / "shard-3" / "metrics.json").read_text())
        self.assertEqual(m["model"], "int-lstm")
        self.assertEqual(m["windows"], len(m["per_window"]))
        self.assertGreater(m["windows"], 0)
        self.assertTrue(m["complete"])


if __name__ == "__main__":
    unittest.main()
