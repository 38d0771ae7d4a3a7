#!/usr/bin/env bash
# Installs the Debian packages the SUMO bridge and its tests need, only those missing (root or
# sudo): Debian's SUMO 1.15 with its Python bindings, gRPC and protobuf for Debian's
# /usr/bin/python3, protoc with the gRPC Python plugin (stubs), PyYAML (deployment-file checks), matplotlib (time-space diagrams), venv (the package tests), g++ (the compiled
# observer of --sumo-only runs, platoon_bridge/observe.py).
set -euo pipefail
pkgs=(sumo sumo-tools python3-grpcio python3-protobuf protobuf-compiler protobuf-compiler-grpc python3-yaml python3-matplotlib python3-venv g++)
missing=()
for p in "${pkgs[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
    echo "install_deps: installing ${missing[*]}"
    SUDO=""
    if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
    echo "install_deps: ${pkgs[*]}: already installed"
fi
