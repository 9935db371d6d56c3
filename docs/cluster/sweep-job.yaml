# A sweep as a Kubernetes Indexed Job: pod i runs shard i of `completions`, writing to a shared
# volume; merge afterwards with
#   dmp-ibvs sweep-merge /results/exp1_starts/shard* -o /results/exp1_starts/merged
# The image (none is shipped) has `dmp-ibvs` on its PATH and this repository's scenes/ and sweeps/
# in its working directory. Keep SHARDS equal to `completions`.
# Checked against the Kubernetes API schema of 1.30 and 1.37 (`kubernetes-validate --strict`, from
# PyPI); not run on a cluster (docs/sweeps.md, "Beyond one machine").
apiVersion: batch/v1
kind: Job
metadata:
  name: dmp-ibvs-sweep-exp1-starts
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimit: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: sweep
          image: dmp-ibvs:latest
          env:
            - name: SHARDS
              value: "8"
          command: ["sh", "-c"]
          args:
            - >-
              dmp-ibvs sweep sweeps/exp1_starts.toml
              -o /results/exp1_starts/shard$JOB_COMPLETION_INDEX
              --jobs 2
              --shard $JOB_COMPLETION_INDEX/$SHARDS
          resources:
            requests:
              cpu: "2"
              memory: 2Gi
          volumeMounts:
            - name: results
              mountPath: /results
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: dmp-ibvs-results
