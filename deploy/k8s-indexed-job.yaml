# hymesh as a Kubernetes Indexed Job: pod K of N (K = $JOB_COMPLETION_INDEX) encodes the inputs of
# shard K/N of a list on a shared volume.
#
#   kubectl apply -f deploy/k8s-indexed-job.yaml
#   kubectl wait --for=condition=complete job/hymesh-encode --timeout=24h
#
# Input i of the list (0-based) belongs to shard i mod N: disjoint shards covering the list.
# Outputs are written atomically and up-to-date ones are skipped, so a retried pod (a failure, an
# evicted node) redoes only what is missing. SHARDS must equal spec.completions.
apiVersion: batch/v1
kind: Job
metadata:
  name: hymesh-encode
  labels:
    app: hymesh-encode
spec:
  completionMode: Indexed
  completions: 16
  parallelism: 8
  # Retries counted per index (Kubernetes >= 1.29), so one bad shard does not use up the others'.
  backoffLimitPerIndex: 3
  maxFailedIndexes: 4
  template:
    metadata:
      labels:
        app: hymesh-encode
    spec:
      restartPolicy: Never
      containers:
        - name: hymesh
          # An image with the hymesh CLI on PATH (deploy/Dockerfile builds one).
          image: hymesh:0.1.0
          imagePullPolicy: IfNotPresent
          env:
            - name: SHARDS
              value: "16"
            - name: PCT
              value: "0.1"
            - name: RAYON_NUM_THREADS
              value: "4"
          command: ["/bin/sh", "-c"]
          args:
            - >-
              mkdir -p /data/encoded &&
              exec hymesh encode --list /data/inputs.txt --shard "$JOB_COMPLETION_INDEX/$SHARDS"
              -o /data/encoded/ --max-error-pct "$PCT" --keep-going --json
              > "/data/encoded/.summary-shard-$JOB_COMPLETION_INDEX-of-$SHARDS.json"
          resources:
            requests:
              cpu: "4"
              memory: 4Gi
            limits:
              memory: 8Gi
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            # ReadWriteMany: every pod reads the inputs and writes its outputs here. The list's
            # relative paths are relative to the list file (/data).
            claimName: hymesh-data
