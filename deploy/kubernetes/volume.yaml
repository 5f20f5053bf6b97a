# The shared volume the parts and the scene live on (ReadWriteMany: every pod writes
# its own part). Copy the scene, its heightmap and meshes to /data before the bake.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: lumel-data
spec:
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 20Gi
