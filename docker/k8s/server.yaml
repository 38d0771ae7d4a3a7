# Inference servers for many simulations at once (docker/README.md, "Beyond one machine").
#
#   kubectl create secret generic platoon-token --from-literal=token="$(openssl rand -hex 24)"
#   kubectl apply -f docker/k8s/server.yaml
#
# Sessions are sticky: a session's per-vehicle LSTM state lives in the memory of the one pod that
# opened it, and every Step of that simulation must reach that pod. gRPC runs over one long-lived
# HTTP/2 connection per client channel, and a ClusterIP Service balances connections (L4), not
# requests, so a simulation stays on the pod its connection went to; sessionAffinity: ClientIP
# also sends a reconnect from the same client pod back to the same server pod. Do not put an
# L7 gRPC balancer (service mesh, per-request Ingress) in front: it would spread one session's
# Steps over pods, and every pod but the first would answer NOT_FOUND. Scaling = more replicas:
# new connections land on the new pods; a pod that goes away loses its sessions (the bridge then
# stops with exit 4, or hands the vehicles to SUMO with --on-server-loss sumo).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: platoon-server
  labels: {app.kubernetes.io/name: platoon-server}
spec:
  replicas: 3
  selector:
    matchLabels: {app.kubernetes.io/name: platoon-server}
  template:
    metadata:
      labels: {app.kubernetes.io/name: platoon-server}
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9464"
        prometheus.io/path: /metrics
    spec:
      # > PLATOON_DRAIN_DEADLINE (10 s): on SIGTERM the pod turns NOT_SERVING (out of the
      # Service), lets in-flight calls finish, then exits.
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
      containers:
        - name: server
          image: platoon-server:0.1.0
          # The image's ENV: PLATOON_MODELS_DIR, PLATOON_MODEL=int-lstm,
          # PLATOON_LISTEN=0.0.0.0:50051, PLATOON_METRICS_LISTEN=0.0.0.0:9464.
          env:
            - name: PLATOON_TOKEN
              valueFrom:
                secretKeyRef: {name: platoon-token, key: token}
            - name: PLATOON_MAX_SESSIONS
              value: "64"
          ports:
            - {name: grpc, containerPort: 50051, protocol: TCP}
            - {name: metrics, containerPort: 9464, protocol: TCP}
          # Kubernetes' native gRPC probes (grpc.health.v1, no token needed). Readiness asks for
          # the named service, which turns NOT_SERVING when the pod starts draining; liveness
          # asks for "" (the server as a whole), which stays SERVING while it drains, so a
          # draining pod is taken out of the Service but not killed early.
          readinessProbe:
            grpc: {port: 50051, service: platoon.v1.CarFollowing}
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            grpc: {port: 50051, service: ""}
            initialDelaySeconds: 10
            periodSeconds: 10
            failureThreshold: 3
          resources:
            # Inference runs on a blocking thread pool; one core serves a few simulations of
            # a few hundred vehicles (measure with `python3 -m platoon_bridge bench`).
            requests: {cpu: "1", memory: 256Mi}
            limits: {memory: 1Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
---
apiVersion: v1
kind: Service
metadata:
  name: platoon-server
  labels: {app.kubernetes.io/name: platoon-server}
spec:
  type: ClusterIP
  selector: {app.kubernetes.io/name: platoon-server}
  # One client pod (one SUMO run) -> one server pod, also across reconnects, for up to 3 h.
  sessionAffinity: ClientIP
  sessionAffinityConfig:
    clientIP: {timeoutSeconds: 10800}
  ports:
    - {name: grpc, port: 50051, targetPort: grpc, protocol: TCP}
    - {name: metrics, port: 9464, targetPort: metrics, protocol: TCP}
