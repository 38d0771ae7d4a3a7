# The drop-in suite and the generated-network sweep as Indexed Jobs, one unit per pod, against
# the servers of server.yaml; their outputs merge into the very table a local run prints.
#
#   kubectl apply -f docker/k8s/server.yaml          # first (and the platoon-token secret)
#   kubectl apply -f docker/k8s/volumes.yaml
#   kubectl apply -f docker/k8s/sweep-job.yaml
#   kubectl wait --for=condition=complete job/platoon-suite job/platoon-sweep --timeout=2h
#   # the tables: one more pod on the same claim (or locally on a copy of it)
#   python3 -m platoon_bridge suite --merge --no-wave-check --out /out/suite   # int-lstm: README
#   bash scripts/sweep_generated.sh /out/sweep --merge
#
# A unit is one scenario x driver run (the suite: scenario, then learned or SUMO's own model;
# the sweep: network, then learned or sumo). Pod k (JOB_COMPLETION_INDEX = k) runs the units at
# positions k mod UNITS, that is unit k when completions = UNITS: `python3 -m platoon_bridge
# suite --list --out X` prints the suite's units (20 for the 10 shipped scenarios), the sweep has
# 10 (scripts/sweep_generated.sh's header). Every pod computes the same list; a SUMO unit opens no
# session. The local form is unchanged: `python3 -m platoon_bridge suite --spawn-server int-lstm
# --no-wave-check --out DIR`, `bash scripts/sweep_generated.sh DIR`. (The servers serve int-lstm,
# which SUMO's safe speed holds to uniform flow on the rings: --no-wave-check reports their waves
# check without failing on it; see README, "In SUMO".)
apiVersion: batch/v1
kind: Job
metadata:
  name: platoon-suite
  labels: {app.kubernetes.io/name: platoon-suite}
spec:
  completionMode: Indexed
  completions: 20
  parallelism: 4
  backoffLimitPerIndex: 1
  template:
    metadata:
      labels: {app.kubernetes.io/name: platoon-suite}
    spec:
      restartPolicy: Never
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
      containers:
        - name: suite
          image: platoon-sumo:0.1.0
          env:
            - {name: UNITS, value: "20"}
            - {name: SERVER_ADDR, value: "platoon-server:50051"}
            - {name: OUT_DIR, value: /out/suite}
            # e.g. "--scenarios ring,onramp --end 300"; the merge must be given the same.
            - {name: SUITE_ARGS, value: ""}
            - name: PLATOON_TOKEN
              valueFrom:
                secretKeyRef: {name: platoon-token, key: token}
          command: ["/bin/sh", "-ec"]
          args:
            - |
              # The token: PLATOON_TOKEN, which the bridge reads (never on the command line).
              exec python3 -m platoon_bridge suite --server "$SERVER_ADDR" \
                --of "$UNITS" $SUITE_ARGS --out "$OUT_DIR"
          volumeMounts:
            - {name: out, mountPath: /out}
          resources:
            requests: {cpu: "1", memory: 512Mi}
      volumes:
        - name: out
          persistentVolumeClaim: {claimName: platoon-out}
---
apiVersion: batch/v1
kind: Job
metadata:
  name: platoon-sweep
  labels: {app.kubernetes.io/name: platoon-sweep}
spec:
  completionMode: Indexed
  completions: 10
  parallelism: 4
  backoffLimitPerIndex: 1
  template:
    metadata:
      labels: {app.kubernetes.io/name: platoon-sweep}
    spec:
      restartPolicy: Never
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
      containers:
        - name: sweep
          image: platoon-sumo:0.1.0
          env:
            - {name: UNITS, value: "10"}
            - {name: PLATOON_SERVER, value: "platoon-server:50051"}
            - {name: OUT_DIR, value: /out/sweep}
            - name: PLATOON_TOKEN
              valueFrom:
                secretKeyRef: {name: platoon-token, key: token}
          command: ["/bin/sh", "-ec"]
          args:
            - |
              exec bash /opt/platoon/scripts/sweep_generated.sh "$OUT_DIR" --of "$UNITS"
          volumeMounts:
            - {name: out, mountPath: /out}
          resources:
            requests: {cpu: "1", memory: 512Mi}
      volumes:
        - name: out
          persistentVolumeClaim: {claimName: platoon-out}
