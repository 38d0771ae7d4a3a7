#!/usr/bin/env bash
# docker/check.sh: builds both images and proves them end to end with real containers (podman;
# Debian 12, root; it installs what it needs itself). Exit 0 only when every step below holds:
#
#   1. images: a Debian base made by debootstrap from the mirror apt uses (no registry), the
#      release binary built on the host, both images built from docker/*.Dockerfile as they are
#      (the base images and the server's binary stage as build arguments / targets); neither
#      runs as root.
#   2. the server container refuses to start without a token; with one, it answers gRPC health
#      from outside (`platoon health` on the host) and its own HEALTHCHECK.
#   3. the compose demo (docker/compose.yaml, podman-compose): the ring road through the server
#      container; summary.json and timespace.png out, every traffic measure equal to the same run
#      without containers.
#   4. `podman kube play` of the server Deployment (k8s/server.yaml) and, as Pods (podman has no
#      Job kind), one index of the replay Job (k8s/replay-job.yaml) and two indices each of the
#      suite and sweep Jobs (k8s/sweep-job.yaml), against that one server; each equal to the same
#      shard or unit run directly; the suite's units merged into the table a local run prints.
#
#   bash docker/check.sh     (7 min on 2 cores with no image present and the binary built, plus a
#                            cold release build the first time; writes $CHECK_WORK)
#
# Environment: PLATOON_DATA_DIR (recorded data for the replay shard; default ../shared/data),
# CARGO_TARGET_DIR (default /var/tmp/platoon-target), CHECK_WORK (default /var/tmp/platoon-check),
# CHECK_NEED_GB (free disk it refuses to start without, default 12: vfs copies whole images).
# The ports 50061 and 9474 (the server container's, on the host network) and 50051 and 9464 (the
# Deployment's, which podman publishes on the host) must be free.
set -euo pipefail
cd "$(dirname "$0")/.."
REPO=$PWD
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-/var/tmp/platoon-target}"
DATA="${PLATOON_DATA_DIR:-$(cd .. && pwd)/shared/data}"
WORK="${CHECK_WORK:-/var/tmp/platoon-check}"
PY=/usr/bin/python3
TOKEN="check-token-$(od -An -N12 -tx1 /dev/urandom | tr -d ' \n')"
BASE=localhost/debian:bookworm
SERVER_IMAGE=platoon-server:0.1.0
SUMO_IMAGE=platoon-sumo:0.1.0
NEED_GB=${CHECK_NEED_GB:-12}
COMPOSE_VERSION=1.6.0    # podman-compose from PyPI (Debian's 1.0.3 ignores internal networks)
export PYTHONPATH="$REPO/sumo_scenarios"
export PLATOON_BIN="$REPO/docker/dist/platoon"
export PLATOON_DATA_DIR="$DATA"
# The shipped models of this checkout, not of wherever the shared target last built the binary
# (it falls back to its build-time source folder).
export PLATOON_MODELS_DIR="$REPO/models"

step() { echo "== check: $*"; }
fail() { echo "docker/check.sh: FAILED: $*" >&2; exit 1; }
REPORT=()
note() { REPORT+=("$1"); echo "   $1"; }
seconds_since() { echo $(($(date +%s) - $1)); }

cleanup() {
    set +e
    podman rm -f check-server >/dev/null 2>&1
    if [ -x "$WORK/compose/bin/podman-compose" ]; then
        "$WORK/compose/bin/podman-compose" -p platoon-check -f docker/compose.yaml down -v >/dev/null 2>&1
    fi
    for f in "$WORK"/kube/*.yaml; do
        [ -e "$f" ] && podman kube down "$f" >/dev/null 2>&1
    done
    podman secret rm platoon-token >/dev/null 2>&1
    podman network rm -f platoon-kube >/dev/null 2>&1
    true
}
trap cleanup EXIT

# --- 0. what this needs ---------------------------------------------------------------------------
step "installing podman, debootstrap, SUMO and the bridge's packages (only what is missing)"
# netavark + aardvark-dns: container names resolve on the compose demo's internal network (with
# Debian's default CNI backend podman disables DNS on internal networks, "dns_enabled": false,
# and the sumo service could not resolve `server`). catatonit: the pause binary from which
# podman builds the infra image of a kube-play pod ("finding pause binary" without it).
# iptables: netavark writes a network's NAT and firewall rules with it, and Debian's podman only
# suggests it: without it no container on a compose network starts ("netavark: No such file or
# directory (os error 2)", measured on a fresh machine, 2026-12-22).
pkgs=(podman buildah debootstrap runc netavark aardvark-dns catatonit iptables python3-venv python3-yaml)
missing=()
for p in "${pkgs[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
bash scripts/install_deps.sh
# FACTS.md ("Containers on these machines"): crun refuses this host's hybrid cgroups and the
# default ulimits exceed the hard limit; vfs is the storage driver that works here. Written only
# where no configuration exists (a machine set up otherwise keeps its own).
mkdir -p /etc/containers
[ -e /etc/containers/containers.conf ] || printf '[containers]\ndefault_ulimits = []\n[engine]\nruntime = "runc"\ncgroup_manager = "cgroupfs"\n[network]\nnetwork_backend = "netavark"\n' \
    > /etc/containers/containers.conf
backend=$(podman info --format '{{.Host.NetworkBackend}}' 2>/dev/null || true)
[ "$backend" = netavark ] || fail "podman's network backend is '$backend', not netavark: container names do not resolve on internal networks with CNI (set network_backend = \"netavark\" under [network] in /etc/containers/containers.conf; podman system reset if CNI networks exist)"
[ -e /etc/containers/storage.conf ] || printf '[storage]\ndriver = "vfs"\nrunroot = "/run/containers/storage"\ngraphroot = "/var/lib/containers/storage"\n' \
    > /etc/containers/storage.conf
mkdir -p "$WORK"
if [ ! -x "$WORK/compose/bin/podman-compose" ]; then
    $PY -m venv "$WORK/compose"
    "$WORK/compose/bin/pip" install -q "podman-compose==$COMPOSE_VERSION"
fi
for port in 50051 9464 50061 9474; do
    if (exec 3<>"/dev/tcp/127.0.0.1/$port") 2>/dev/null; then fail "port $port is in use"; fi
done
test -d "$DATA/platoons" || fail "no recorded data at $DATA (set PLATOON_DATA_DIR)"
# vfs stores every image and every container as a full copy: at the peak (a rebuilt SUMO image
# beside the one it replaces, the build's own working copy and a running SUMO container) this
# needs about 4 copies of the 2.4 GB SUMO image.
storage=$(podman info --format '{{.Store.GraphRoot}}' 2>/dev/null || echo /var/lib/containers/storage)
mkdir -p "$storage"
free_gb=$(($(df --output=avail -k "$storage" | tail -1) / 1048576))
((free_gb >= NEED_GB)) || fail "only $free_gb GB free under $storage, $NEED_GB GB needed (podman system df shows what podman holds; podman image prune removes untagged images)"
note "disk: $free_gb GB free under $storage (needs $NEED_GB)"

# --- 1. images ------------------------------------------------------------------------------------
step "base image $BASE (debootstrap minbase from the mirror apt uses)"
if ! podman image exists "$BASE"; then
    t0=$(date +%s)
    MIRROR=$(sed -n 's/^URIs: //p' /etc/apt/sources.list.d/debian.sources 2>/dev/null | head -1)
    MIRROR=${MIRROR:-http://deb.debian.org/debian}
    rm -rf "$WORK/rootfs"
    debootstrap --variant=minbase bookworm "$WORK/rootfs" "$MIRROR" > "$WORK/debootstrap.log" 2>&1 \
        || fail "debootstrap (see $WORK/debootstrap.log)"
    tar -C "$WORK/rootfs" -c . | podman import \
        --change 'ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin' - "$BASE" >/dev/null
    rm -rf "$WORK/rootfs"
    note "base image: made in $(seconds_since "$t0") s"
else
    note "base image: present"
fi

step "the release binary (built on the host: no rust image here), stripped into docker/dist/"
t0=$(date +%s)
cargo build --release --locked --bin platoon 2>&1 | tail -1
install -D -s "$CARGO_TARGET_DIR/release/platoon" docker/dist/platoon
note "binary: cargo build --release $(seconds_since "$t0") s (incremental), $(du -k docker/dist/platoon | cut -f1) KiB stripped"

build() {  # image dockerfile args...
    local image=$1 file=$2; shift 2
    local t0; t0=$(date +%s)
    # The image this build replaces: removed once the new one is tagged, so that repeated runs on
    # one machine do not pile up untagged copies (2.4 GB each for the SUMO image under vfs; a CI
    # machine that had run this a score of times ran out of disk in the sweep Pods, 2026-12-22).
    local old; old=$(podman image inspect "$image" --format '{{.Id}}' 2>/dev/null || true)
    # --layers=false: vfs copies the whole tree at every committed layer (minutes per image).
    podman build --network host --format docker --layers=false --ignorefile "$file.dockerignore" -f "$file" \
        -t "$image" "$@" . > "$WORK/build.$(basename "$file").log" 2>&1 \
        || { tail -20 "$WORK/build.$(basename "$file").log"; fail "podman build $file"; }
    local id; id=$(podman image inspect "$image" --format '{{.Id}}')
    if [ -n "$old" ] && [ "$old" != "$id" ]; then
        podman rmi "$old" >/dev/null 2>&1 || note "the previous $image ($old) is still in use: kept"
    fi
    local size; size=$(podman image inspect "$image" --format '{{.Size}}')
    note "image $image: built in $(seconds_since "$t0") s, $((size / 1000000)) MB"
    local user; user=$(podman image inspect "$image" --format '{{.Config.User}}')
    case "$user" in ""|0|0:*|root|root:*) fail "$image runs as root (USER '$user')" ;; esac
}
step "images"
build "$SERVER_IMAGE" docker/server.Dockerfile --target prebuilt --build-arg "RUNTIME_IMAGE=$BASE"
build "$SUMO_IMAGE" docker/sumo.Dockerfile --build-arg "BASE_IMAGE=$BASE" --build-arg "SERVER_IMAGE=$SERVER_IMAGE"
for image in "$BASE" "$SERVER_IMAGE" "$SUMO_IMAGE"; do
    podman image exists "$image" || fail "$image is gone after the builds"
done
for image in "$SERVER_IMAGE" "$SUMO_IMAGE"; do
    uid=$(podman run --rm --network none --entrypoint /usr/bin/id "$image" -u)
    [ "$uid" = 10001 ] || fail "$image runs as uid $uid"
done
note "both images run as uid 10001"
step "the SUMO image alone: its own platoon binary serves the shipped model"
podman run --rm --network none "$SUMO_IMAGE" scenario --spawn-server int-lstm --config ring --end 60 \
    --out /tmp/ring > "$WORK/sumo-alone.log" 2>&1 || { tail -20 "$WORK/sumo-alone.log"; fail "scenario --spawn-server in the SUMO image"; }
note "SUMO image alone: $(grep -m1 'driving' "$WORK/sumo-alone.log")"

# --- 2. the server container ------------------------------------------------------------------------
step "the server container refuses to start without a token"
set +e
refusal=$(podman run --rm --network host "$SERVER_IMAGE" 2>&1)
rc=$?
set -e
[ "$rc" -ne 0 ] || fail "the server started without a token"
grep -q "PLATOON_TOKEN" <<<"$refusal" || fail "the refusal does not name PLATOON_TOKEN: $refusal"
note "no token: exit $rc, '$(grep -o 'is not a loopback address.*' <<<"$refusal" | head -1)'"

step "the server container with a token: health from outside and its own HEALTHCHECK"
podman run -d --name check-server --network host -e PLATOON_TOKEN="$TOKEN" \
    -e PLATOON_LISTEN=0.0.0.0:50061 -e PLATOON_METRICS_LISTEN=0.0.0.0:9474 "$SERVER_IMAGE" >/dev/null 2>&1
ok=""
for _ in $(seq 1 50); do
    if "$PLATOON_BIN" health --addr 127.0.0.1:50061 >/dev/null; then ok=1; break; fi
    sleep 0.2
done
[ -n "$ok" ] || { podman logs check-server; fail "the server container is not SERVING"; }
note "from the host: $("$PLATOON_BIN" health --addr 127.0.0.1:50061)"
podman healthcheck run check-server 2>/dev/null || fail "the image's HEALTHCHECK failed"
note "HEALTHCHECK: $(podman inspect check-server --format '{{.State.Health.Status}}')"
podman stop -t 20 check-server >/dev/null 2>&1
[ "$(podman inspect check-server --format '{{.State.ExitCode}}')" = 0 ] || fail "the server did not stop cleanly on SIGTERM"
podman rm check-server >/dev/null 2>&1

# Traffic measures of two summary.json files equal (all but where and how fast it ran).
same_summary() {  # a.json b.json what
    $PY - "$@" <<'EOF'
import json, sys
a, b, what = json.load(open(sys.argv[1])), json.load(open(sys.argv[2])), sys.argv[3]
skip = {"config", "timing"}
diff = [k for k in sorted(set(a) | set(b)) if k not in skip and a.get(k) != b.get(k)]
if diff:
    for k in diff:
        print(f"   {what}: {k}: {a.get(k)!r} vs {b.get(k)!r}")
    sys.exit(f"docker/check.sh: FAILED: {what}: {len(diff)} measure(s) differ")
n = len([k for k in a if k not in skip])
print(f"   {what}: all {n} measures equal (mean speed {a['mean_speed_mps']:.3f} m/s, "
      f"{a['departed']} departed, {a['arrived']} arrived, {a['driven_vehicles']} driven)")
EOF
}

# --- 3. the compose demo ------------------------------------------------------------------------------
step "the compose demo (podman-compose $COMPOSE_VERSION): the ring road through the server container"
rm -rf "$WORK/compose-out" "$WORK/direct"
t0=$(date +%s)
"$WORK/compose/bin/podman-compose" -p platoon-check -f docker/compose.yaml up --abort-on-container-exit \
    > "$WORK/compose.log" 2>&1 || { tail -30 "$WORK/compose.log"; fail "compose up"; }
sumo_ctr=$(podman ps -a --filter label=com.docker.compose.project=platoon-check \
    --filter label=com.docker.compose.service=sumo --format '{{.Names}}' | head -1)
[ -n "$sumo_ctr" ] || fail "no sumo container from compose"
[ "$(podman inspect "$sumo_ctr" --format '{{.State.ExitCode}}')" = 0 ] || { tail -30 "$WORK/compose.log"; fail "the compose sumo service failed"; }
podman cp "$sumo_ctr:/out/ring" "$WORK/compose-out"
"$WORK/compose/bin/podman-compose" -p platoon-check -f docker/compose.yaml down -v >/dev/null 2>&1
test -s "$WORK/compose-out/timespace.png" || fail "compose: no timespace.png"
note "compose up: $(seconds_since "$t0") s; summary.json and timespace.png out"
# The same run without containers: the same command, the same binary, a local server.
cmd=$($PY -c 'import yaml, shlex; c = yaml.safe_load(open("docker/compose.yaml"))["services"]["sumo"]["command"]; i = c.index("--server"); print(shlex.join(c[:i] + c[i + 2:c.index("--out")]))')
model=$($PY -c 'import yaml; print(yaml.safe_load(open("docker/compose.yaml"))["services"]["server"]["environment"]["PLATOON_MODEL"])')
# shellcheck disable=SC2086
$PY -m platoon_bridge $cmd --spawn-server "$model" --out "$WORK/direct/ring" > "$WORK/direct-ring.log" 2>&1 \
    || { tail -20 "$WORK/direct-ring.log"; fail "the ring without containers"; }
same_summary "$WORK/compose-out/summary.json" "$WORK/direct/ring/summary.json" "compose vs direct ($cmd)"

# --- 4. the cluster layout with podman kube play ------------------------------------------------------
step "podman kube play: the server Deployment (k8s/server.yaml)"
mkdir -p "$WORK/kube"
rm -rf "$WORK/kube-out"; mkdir -p "$WORK/kube-out"; chown 10001:10001 "$WORK/kube-out"
# The Secret the manifests name: podman 4.3's kube play reads a secretKeyRef from a podman
# secret holding the Kubernetes Secret's `data` (JSON, base64 values).
podman secret rm platoon-token >/dev/null 2>&1 || true
printf '{"token":"%s"}' "$(printf '%s' "$TOKEN" | base64 -w0)" | podman secret create platoon-token - >/dev/null
# podman publishes every declared containerPort on the host: a second replica could not bind
# it. One replica, the manifest otherwise as it is.
$PY -c 'import sys, yaml
docs = [d for d in yaml.safe_load_all(open(sys.argv[1])) if d]
for d in docs:
    if d["kind"] == "Deployment":
        d["spec"]["replicas"] = 1
yaml.safe_dump_all(docs, open(sys.argv[2], "w"), sort_keys=False)' docker/k8s/server.yaml "$WORK/kube/server.yaml"
# A network of its own, as a cluster's pod network: every Pod gets an address of its own.
podman network rm -f platoon-kube >/dev/null 2>&1 || true
podman network create platoon-kube >/dev/null
podman kube play --network platoon-kube "$WORK/kube/server.yaml" > "$WORK/kube-server.log" 2>&1 \
    || { cat "$WORK/kube-server.log"; fail "kube play server.yaml"; }
server_ctr=$(podman ps --filter label=app.kubernetes.io/name=platoon-server --format '{{.Names}}' | grep -v infra | head -1)
[ -n "$server_ctr" ] || { podman ps -a; fail "no server container from the Deployment"; }
SERVER_IP=$(podman inspect "$server_ctr" --format '{{(index .NetworkSettings.Networks "platoon-kube").IPAddress}}')
ok=""
for _ in $(seq 1 100); do
    if "$PLATOON_BIN" health --addr "$SERVER_IP:50051" >/dev/null; then ok=1; break; fi
    sleep 0.2
done
[ -n "$ok" ] || { podman logs "$server_ctr" | tail; fail "the Deployment's server is not SERVING at $SERVER_IP:50051"; }
note "Deployment played (one replica, $server_ctr): $("$PLATOON_BIN" health --addr "$SERVER_IP:50051")"

# A Job's pod template as a Pod (podman kube play has no Job kind): index K's environment
# (JOB_COMPLETION_INDEX, as the Job controller sets it), the Service's name (platoon-server)
# resolved to the Deployment's pod by a host alias (podman has no Services), the claims as host
# folders.
job_pod() {  # file job index out.yaml [NAME=VALUE env overrides...]
    $PY - "$@" "DATA=$DATA" "OUT=$WORK/kube-out" "SERVER_IP=$SERVER_IP" <<'EOF'
import sys, yaml
src, job_name, index, dst, *rest = sys.argv[1:]
kv = dict(r.split("=", 1) for r in rest)
data, out, server_ip = kv.pop("DATA"), kv.pop("OUT"), kv.pop("SERVER_IP")
[job] = [d for d in yaml.safe_load_all(open(src)) if d and d["kind"] == "Job"
         and d["metadata"]["name"] == job_name]
spec = job["spec"]["template"]["spec"]
[ctr] = spec["containers"]
env = [e for e in ctr["env"] if e["name"] not in kv]
env += [{"name": k, "value": v} for k, v in kv.items()]
ctr["env"] = env + [{"name": "JOB_COMPLETION_INDEX", "value": index}]
claims = {"platoon-data": data, "platoon-out": out}
spec["volumes"] = [{"name": v["name"], "hostPath": {
    "path": claims[v["persistentVolumeClaim"]["claimName"]], "type": "Directory"}}
    for v in spec["volumes"]]
spec["hostAliases"] = [{"ip": server_ip, "hostnames": ["platoon-server"]}]
pod = {"apiVersion": "v1", "kind": "Pod",
       "metadata": {"name": f"{job_name}-{index}", "labels": job["spec"]["template"]["metadata"]["labels"]},
       "spec": spec}
yaml.safe_dump(pod, open(dst, "w"), sort_keys=False)
EOF
}
run_pod() {  # pod.yaml name container
    podman kube play --network platoon-kube "$1" > "$WORK/kube-$2.log" 2>&1 || { cat "$WORK/kube-$2.log"; fail "kube play $2"; }
    local rc; rc=$(podman wait "$2-$3")
    podman logs "$2-$3" > "$WORK/kube-$2.out" 2>&1 || true
    # Each finished Pod's containers hold a full copy of their image under vfs: freed at once.
    podman kube down "$1" >/dev/null 2>&1 || true
    [ "$rc" = 0 ] || { tail -30 "$WORK/kube-$2.out"; fail "pod $2 exited with $rc"; }
}

step "the replay Job (k8s/replay-job.yaml), index 3 of its 8 shards, as a Pod"
t0=$(date +%s)
job_pod docker/k8s/replay-job.yaml platoon-replay 3 "$WORK/kube/replay-3.yaml"
run_pod "$WORK/kube/replay-3.yaml" platoon-replay-3 replay
m="$WORK/kube-out/shard-3/metrics.json"
test -s "$m" || fail "the replay shard wrote no metrics.json"
note "replay shard 3: $(seconds_since "$t0") s"
ids=$($PY -c 'import json, sys; print(",".join(w["window"] for w in json.load(open(sys.argv[1]))["per_window"]))' "$m")
$PY -m platoon_bridge replay --spawn-server int-lstm --split i80-lane2 --windows "$ids" \
    --out "$WORK/direct/replay-3" > "$WORK/direct-replay.log" 2>&1 || { tail -20 "$WORK/direct-replay.log"; fail "the shard run directly"; }
$PY - "$m" "$WORK/direct/replay-3/metrics.json" <<'EOF' || exit 1
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:])
keys = ("windows", "mae_m", "mmaae_m", "per_window")
bad = [k for k in keys if a[k] != b[k]] + [f"sumo_idm.{k}" for k in ("mae_m", "mmaae_m")
                                           if a["sumo_idm"][k] != b["sumo_idm"][k]]
if bad:
    sys.exit(f"docker/check.sh: FAILED: replay shard vs direct: {bad} differ")
print(f"   replay shard 3 vs direct: {a['windows']} windows, MAE {a['mae_m']:.4f} m, MMaAE "
      f"{a['mmaae_m']:.4f} m (SUMO-IDM {a['sumo_idm']['mae_m']:.4f} m): equal, window by window")
EOF

step "the suite Job (k8s/sweep-job.yaml), indices 0 and 1 (the ring, learned and SUMO), as Pods"
t0=$(date +%s)
for k in 0 1; do
    job_pod docker/k8s/sweep-job.yaml platoon-suite $k "$WORK/kube/suite-$k.yaml" \
        UNITS=2 "SUITE_ARGS=--scenarios ring"
    run_pod "$WORK/kube/suite-$k.yaml" "platoon-suite-$k" suite
done
note "suite units 0, 1: $(seconds_since "$t0") s"
podman run --rm --network none -v "$WORK/kube-out:/out" "$SUMO_IMAGE" suite --merge --scenarios ring \
    --no-wave-check --out /out/suite > "$WORK/suite-merge.log" 2>&1 || { cat "$WORK/suite-merge.log"; fail "suite --merge in the container"; }
$PY -m platoon_bridge suite --spawn-server int-lstm --scenarios ring --no-wave-check --out "$WORK/direct/suite" \
    > "$WORK/direct-suite.log" 2>&1 || { tail -20 "$WORK/direct-suite.log"; fail "the suite run directly"; }
rows() { grep '^| ring |' "$1"; }
[ "$(rows "$WORK/kube-out/suite/suite.md")" = "$(rows "$WORK/direct/suite/suite.md")" ] \
    || { diff <(rows "$WORK/kube-out/suite/suite.md") <(rows "$WORK/direct/suite/suite.md"); fail "the merged suite table differs from the local one"; }
note "suite: the merged table of the two Pods' units equals the local run's, row for row"
rows "$WORK/kube-out/suite/suite.md" | sed 's/^/   /'

step "the sweep Job (k8s/sweep-job.yaml), indices 0 and 1 (spider_tls, learned and sumo), as Pods"
t0=$(date +%s)
for k in 0 1; do
    job_pod docker/k8s/sweep-job.yaml platoon-sweep $k "$WORK/kube/sweep-$k.yaml"
    run_pod "$WORK/kube/sweep-$k.yaml" "platoon-sweep-$k" sweep
done
note "sweep units 0, 1: $(seconds_since "$t0") s"
for k in 0 1; do
    # The Pods' server serves int-lstm (k8s/), so the direct run drives the same model.
    PLATOON_SWEEP_MODEL=int-lstm bash scripts/sweep_generated.sh "$WORK/direct/sweep" --of 10 --index $k > "$WORK/direct-sweep-$k.log" 2>&1 \
        || { tail -20 "$WORK/direct-sweep-$k.log"; fail "sweep unit $k run directly"; }
done
for mode in learned sumo; do
    same_summary "$WORK/kube-out/sweep/out/spider_tls.$mode/summary.json" \
        "$WORK/direct/sweep/out/spider_tls.$mode/summary.json" "sweep spider_tls $mode: Pod vs direct"
done

step "every check held"
printf '%s\n' "${REPORT[@]}" > "$WORK/report.txt"
printf '   %s\n' "${REPORT[@]}"
echo "docker/check.sh: OK (report: $WORK/report.txt)"
