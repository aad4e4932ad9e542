apiVersion: v1
kind: ConfigMap
metadata:
  name: plantbranch
data:
  # Every setting of `plantbranch serve --help`; the README's configuration table explains each.
  PLANTBRANCH_ADDR: "0.0.0.0:8080"
  PLANTBRANCH_MAX_BODY_BYTES: "20971520"
  PLANTBRANCH_MAX_PIXELS: "40000000"
  PLANTBRANCH_WORKERS: "2"
  PLANTBRANCH_QUEUE: "4"
  # Longest a request waits for a free slot before its 503 (0: refuse at once).
  PLANTBRANCH_ADMISSION_WAIT_MS: "50"
  PLANTBRANCH_TIMEOUT_MS: "30000"
  PLANTBRANCH_BODY_TIMEOUT_MS: "60000"
  # Request headers within this (also how long a kept-alive connection may stay idle).
  PLANTBRANCH_HEADER_TIMEOUT_MS: "10000"
  # Connections served at once; one beyond is closed unread (the Service retries another pod).
  PLANTBRANCH_MAX_CONNECTIONS: "256"
  # The memory plan (README, Deployment) reads the pod's memory limit from the cgroup; set these
  # only to override it: PLANTBRANCH_MEMORY_BYTES (bytes), PLANTBRANCH_PIXEL_BUDGET (pixels).
  PLANTBRANCH_LOG_FORMAT: "json"
  # Comma-separated exact origins (https://dash.example.org) or "*"; empty: no CORS headers.
  PLANTBRANCH_CORS_ORIGINS: ""
  # Comma-separated keys; empty: /v1/* is open. Put real keys in a Secret, not here:
  # env: [{name: PLANTBRANCH_API_KEYS, valueFrom: {secretKeyRef: {name: plantbranch, key: api-keys}}}]
  PLANTBRANCH_API_KEYS: ""
