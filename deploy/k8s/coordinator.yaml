# The coordinator as a Job: reads the job file from a ConfigMap, finds the workers through the
# headless Service's DNS name, writes its results to /out (an emptyDir here; use a
# PersistentVolumeClaim to keep them, and `--resume` after a restart).
apiVersion: v1
kind: ConfigMap
metadata:
  name: lvcal-job
data:
  job.json: |
    {
      "kind": "calibrate",
      "ventricle": "/opt/lvcal/examples/lv-coarse.json",
      "cycle": {"step_control": {"geometric": {"growth": 1.25}}, "initial_step_s": 0.001, "max_step_s": 0.01},
      "parameters": [
        {"name": "t_max_kpa", "start": 135.7, "lower": 100.0, "upper": 200.0},
        {"name": "b_per_um", "start": 2.8, "lower": 1.0, "upper": 4.75},
        {"name": "m_s_per_um", "start": 2.2, "lower": 1.95, "upper": 3.0},
        {"name": "compliance_mm3_per_kpa", "start": 3000.0, "lower": 1000.0, "upper": 4500.0},
        {"name": "resistance_kpa_s_per_mm3", "start": 3.0e-5, "lower": 1.0e-5, "upper": 1.0e-4},
        {"name": "characteristic_resistance_kpa_s_per_mm3", "start": 1.5e-6, "lower": 1.0e-6, "upper": 9.0e-6}
      ],
      "data": {"recording": "/opt/lvcal/examples/data/systolic.csv", "compare": "series"},
      "optimiser": {"evaluation_precision": 1e-8, "eps_reduction": 1e-3, "trial_batch": 2}
    }
---
apiVersion: batch/v1
kind: Job
metadata:
  name: lvcal-coordinator
spec:
  backoffLimit: 2
  activeDeadlineSeconds: 7200
  template:
    spec:
      restartPolicy: OnFailure
      containers:
        - name: coordinator
          image: lvcal:latest
          command: ["/usr/local/bin/coordinator"]
          args: ["--job", "/etc/lvcal-job/job.json", "--out", "/out", "--workers-dns", "lvcal-workers:50051",
                 "--token-file", "/etc/lvcal/token", "--wait-for-workers", "300", "--threads", "1"]
          volumeMounts:
            - {name: job, mountPath: /etc/lvcal-job, readOnly: true}
            - {name: token, mountPath: /etc/lvcal, readOnly: true}
            - {name: out, mountPath: /out}
      volumes:
        - name: job
          configMap: {name: lvcal-job}
        - name: token
          secret: {secretName: lvcal-token}
        - name: out
          emptyDir: {}
