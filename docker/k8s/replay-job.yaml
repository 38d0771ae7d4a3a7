# The i80-lane2 replay set, sharded across pods, against the servers of server.yaml.
#
#   kubectl apply -f docker/k8s/server.yaml          # first (and the platoon-token secret)
#   kubectl apply -f docker/k8s/volumes.yaml         # the claims (fill platoon-data first)
#   kubectl apply -f docker/k8s/replay-job.yaml
#   kubectl wait --for=condition=complete job/platoon-replay --timeout=1h
#
# An Indexed Job: pod k (JOB_COMPLETION_INDEX = k, 0 <= k < SHARDS) replays the windows whose
# position in the split's evaluation order is k modulo SHARDS. The bridge's `replay` selects
# windows with --windows (ids `source/span@start`); the ids come from the bridge's own loader
# (platoon_bridge.data.load_eval_windows, the order `platoon eval` uses), so every pod computes
# the same partition and the shards are disjoint and cover the set. Each pod opens its own session
# on one server pod (session affinity, server.yaml) and writes OUT_DIR/shard-k/metrics.json; the
# shards combine exactly (docker/README.md). SHARDS must equal `completions`.
#
# Recorded NGSIM data cannot ship with the project: put the tidy platoons/ folder on the
# platoon-data volume (PLATOON_DATA_DIR=/data, files /data/platoons/ngsim_i80*.csv.gz).
apiVersion: batch/v1
kind: Job
metadata:
  name: platoon-replay
  labels: {app.kubernetes.io/name: platoon-replay}
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 4
  backoffLimitPerIndex: 2
  template:
    metadata:
      labels: {app.kubernetes.io/name: platoon-replay}
    spec:
      restartPolicy: Never
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
      containers:
        - name: replay
          image: platoon-sumo:0.1.0
          env:
            - {name: SHARDS, value: "8"}
            - {name: SERVER_ADDR, value: "platoon-server:50051"}
            - {name: OUT_DIR, value: /out}
            - {name: PLATOON_DATA_DIR, value: /data}
            - name: PLATOON_TOKEN
              valueFrom:
                secretKeyRef: {name: platoon-token, key: token}
          command: ["/bin/sh", "-ec"]
          args:
            - |
              ids=$(python3 - <<'EOF'
              import os
              from platoon_bridge import data
              k, n = int(os.environ["JOB_COMPLETION_INDEX"]), int(os.environ["SHARDS"])
              ws = data.load_eval_windows(None, "i80-lane2")
              print(",".join(w.id for i, w in enumerate(ws) if i % n == k))
              EOF
              )
              if [ -z "$ids" ]; then echo "shard $JOB_COMPLETION_INDEX of $SHARDS: no windows"; exit 0; fi
              # The bridge reads the token from PLATOON_TOKEN (not on the command line, where
              # any process listing in the pod would show it).
              exec python3 -m platoon_bridge replay --server "$SERVER_ADDR" \
                --split i80-lane2 --windows "$ids" --out "$OUT_DIR/shard-$JOB_COMPLETION_INDEX"
          volumeMounts:
            - {name: data, mountPath: /data, readOnly: true}
            - {name: out, mountPath: /out}
          resources:
            requests: {cpu: "1", memory: 512Mi}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: platoon-data, readOnly: true}
        - name: out
          persistentVolumeClaim: {claimName: platoon-out}
