# After deploy/k8s-demo-job.yaml has completed: checks that the shared volume holds every frame
# of the demo (`game gif --demo` refuses a gap, naming the first missing frame) and writes
# /frames/light_kinds.gif from them.
#
#     kubectl apply -f deploy/k8s-demo-gif.yaml
#     kubectl wait --for=condition=complete job/demo-light-kinds-gif --timeout=30m
#     kubectl logs job/demo-light-kinds-gif      # "240 frames written to /frames/light_kinds.gif"
apiVersion: batch/v1
kind: Job
metadata:
  name: demo-light-kinds-gif
spec:
  backoffLimit: 0
  template:
    spec:
      restartPolicy: Never
      securityContext:
        runAsUser: 1000
        fsGroup: 1000
      containers:
        - name: gif
          image: scene-engine:latest
          args: ["gif", "/frames", "--demo", "/app/assets/demos/light_kinds.ron", "--out", "/frames/light_kinds.gif"]
          volumeMounts:
            - name: frames
              mountPath: /frames
      volumes:
        - name: frames
          persistentVolumeClaim:
            claimName: demo-frames
