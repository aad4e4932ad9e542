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
  PLANTBRANCH_TIMEOUT_MS: "30000"
  PLANTBRANCH_LOG_FORMAT: "json"
