# A Kubernetes Indexed Job that bakes a set of scenes in 4 shards. Each pod gets
# JOB_COMPLETION_INDEX (0..3) from Kubernetes; `--shard auto/4` reads it and bakes every 4th
# scene (sorted by path) from that index. Outputs land in one shared volume, one folder per
# scene, so the shards never write the same file. Re-running the Job skips unchanged scenes.
apiVersion: batch/v1
kind: Job
metadata:
  name: lightbake-nightly
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimit: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: bake
          image: registry.example/lightbake:latest
          command: ["lightbake", "bake", "--manifest", "/scenes/bake.toml", "--out", "/out", "--shard", "auto/4", "--quiet"]
          resources:
            requests: {cpu: "2", memory: "8Gi"}
            limits: {cpu: "2", memory: "8Gi"}
          volumeMounts:
            - {name: scenes, mountPath: /scenes, readOnly: true}
            - {name: out, mountPath: /out}
      volumes:
        - name: scenes
          persistentVolumeClaim: {claimName: lightbake-scenes}
        - name: out
          persistentVolumeClaim: {claimName: lightbake-out}
