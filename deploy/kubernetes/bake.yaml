# One part of the bake per completion index: an Indexed Job gives each pod
# JOB_COMPLETION_INDEX, which `lumel bake --tiles N` reads when --tile-index is absent.
# The scene and its files are on the shared volume at /data; parts go to /data/parts.
#   kubectl apply -f deploy/kubernetes/bake.yaml
#   kubectl wait --for=condition=complete --timeout=24h job/lumel-bake
#   kubectl apply -f deploy/kubernetes/merge.yaml
apiVersion: batch/v1
kind: Job
metadata:
  name: lumel-bake
spec:
  completionMode: Indexed
  completions: 8          # N parts; keep equal to TILES below
  parallelism: 4          # P pods at a time
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: bake
          image: lumel:latest
          env:
            - name: SCENE
              value: /data/scene.ini
            - name: PARTS
              value: /data/parts
            - name: TILES
              value: "8"
          command: ["sh", "-c"]
          args:
            - mkdir -p "$(PARTS)" && lumel bake "$(SCENE)" --tiles "$(TILES)" -o "$(PARTS)/part-$(JOB_COMPLETION_INDEX).exr" --quiet
          resources:
            requests:
              cpu: "2"
              memory: 4Gi
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: lumel-data
