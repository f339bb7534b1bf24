# Kubernetes Indexed Job: one pod per Prosody job line; prosody reads JOB_COMPLETION_INDEX.
# Set completions to $(prosody plan job.json | wc -l). Exit 65/66 (bad input) fails the index without
# retries; 75 (retryable) is retried up to backoffLimitPerIndex.
apiVersion: batch/v1
kind: Job
metadata:
  name: prosody-bake
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 2
  backoffLimitPerIndex: 2
  podFailurePolicy:
    rules:
      - action: FailIndex
        onExitCodes: {operator: In, values: [64, 65, 66]}
  template:
    spec:
      restartPolicy: Never
      terminationGracePeriodSeconds: 30
      containers:
        - name: prosody
          image: prosody:latest
          command: ["prosody", "bake", "/jobs/job.json", "--machine-readable"]
          volumeMounts: [{name: jobs, mountPath: /jobs}]
      volumes:
        - name: jobs
          persistentVolumeClaim: {claimName: prosody-jobs}
