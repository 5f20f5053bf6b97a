# The final step, once every part of job/lumel-bake is complete: merge the parts into
# the lightmap (blurred as the scene says) on the shared volume.
apiVersion: batch/v1
kind: Job
metadata:
  name: lumel-merge
spec:
  completions: 1
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: lumel:latest
          env:
            - name: PARTS
              value: /data/parts
            - name: OUT
              value: /data/lightmap.exr
          command: ["sh", "-c"]
          args:
            - lumel merge "$(PARTS)"/part-*.exr -o "$(OUT)"
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: lumel-data
