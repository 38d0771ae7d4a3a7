# The claims the Jobs mount (replay-job.yaml, sweep-job.yaml): apply once, before them.
#
#   kubectl apply -f docker/k8s/volumes.yaml
# The recorded data (fill it once, e.g. `kubectl cp` into a pod that mounts it); the replay pods
# mount it read-only from several nodes. On a one-node cluster ReadWriteOnce is enough.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: platoon-data
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests: {storage: 2Gi}
---
# Every shard and unit writes its own folder: the claim must be writable from several nodes at once
# (ReadWriteMany, e.g. NFS/CephFS/EFS), or set parallelism: 1.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: platoon-out
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests: {storage: 1Gi}
