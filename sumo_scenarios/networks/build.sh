#!/usr/bin/env bash
# Regenerates the checked-in *.net.xml from the plain XML next to it (deterministic netconvert).
set -euo pipefail
export SUMO_HOME="${SUMO_HOME:-/usr/share/sumo}"
cd "$(dirname "$0")"
netconvert --no-turnarounds -n i80.nod.xml -e i80.edg.xml -o i80.net.xml --no-warnings
netconvert --no-turnarounds -n ring.nod.xml -e ring.edg.xml -o ring.net.xml --no-warnings
netconvert --no-turnarounds -n onramp.nod.xml -e onramp.edg.xml -x onramp.con.xml -o onramp.net.xml --no-warnings
netconvert --no-turnarounds -n lanedrop.nod.xml -e lanedrop.edg.xml -x lanedrop.con.xml -o lanedrop.net.xml --no-warnings
netconvert --no-turnarounds --tls.cycle.time 60 -n arterial.nod.xml -e arterial.edg.xml -o arterial.net.xml --no-warnings
netconvert --no-turnarounds -n crossing.nod.xml -e crossing.edg.xml -o crossing.net.xml --no-warnings
netconvert --no-turnarounds -n speedzone.nod.xml -e speedzone.edg.xml -o speedzone.net.xml --no-warnings
netconvert --no-turnarounds -n offramp.nod.xml -e offramp.edg.xml -x offramp.con.xml -o offramp.net.xml --no-warnings
