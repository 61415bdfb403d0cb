# A demo rendered by a Kubernetes Indexed Job: 8 pods, each `game demo --shard auto/8`, which
# reads its 0-based index from JOB_COMPLETION_INDEX (set by Kubernetes for Indexed Jobs) and
# writes its frames, named by their number in the whole demo, into one shared volume.
# docs/BATCH.md has the steps; deploy/k8s-demo-gif.yaml checks the result and makes the GIF.
#
#     kubectl apply -f deploy/k8s-demo-job.yaml
#     kubectl wait --for=condition=complete job/demo-light-kinds --timeout=1h
#
# Shards: completions, parallelism and the N of --shard auto/N must be the same number
# (tests/batch.rs holds them equal).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: demo-frames
spec:
  # Pods on different nodes write to it at once: the storage class must offer ReadWriteMany
  # (NFS, CephFS, a cloud file store).
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 2Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: demo-light-kinds
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  # A failed pod is retried with the same index; its partial frame is a hidden file, never a
  # truncated frame.
  backoffLimit: 16
  template:
    spec:
      restartPolicy: Never
      securityContext:
        runAsUser: 1000
        fsGroup: 1000
      containers:
        - name: render
          image: scene-engine:latest
          # The image's ENTRYPOINT is `game`.
          args: ["demo", "/app/assets/demos/light_kinds.ron", "--headless", "--shard", "auto/8", "--out", "/frames", "--size", "1280x720"]
          resources:
            requests:
              cpu: "2"
              memory: 1Gi
            limits:
              memory: 2Gi
          volumeMounts:
            - name: frames
              mountPath: /frames
      volumes:
        - name: frames
          persistentVolumeClaim:
            claimName: demo-frames
