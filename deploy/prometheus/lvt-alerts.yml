# Alert rules for a Large Volume TRACK lab (docs/operations.md, "Alarms"). Put this file
# beside the prometheus.yml that `lvt prometheus-config` writes (its rule_files names it).
# Each alert's `action` says what to do; the thresholds are the project's defaults for a
# 200 Hz lab, chosen from what the services measure on a quiet machine (docs/metrics.md).
groups:
  - name: lvt
    rules:
      - alert: LvtServiceDown
        expr: up{job="lvt"} == 0
        for: 30s
        labels: {severity: critical}
        annotations:
          summary: "{{ $labels.service_name }}@{{ $labels.service_instance }} is not answering its metrics"
          action: "systemctl status lvt-<service>[@<unit>]; journalctl -u it. systemd restarts a crashed service; exit 78 means its configuration was refused and it is not restarted."
      - alert: LvtServiceFailed
        expr: lvt_service_state == 4
        labels: {severity: critical}
        annotations:
          summary: "{{ $labels.service_name }}@{{ $labels.service_instance }} reports FAILED"
          action: "Its last log lines say why (journalctl -u lvt-<service>); it exits and systemd restarts it unless the cause is its configuration."
      - alert: LvtServiceDegraded
        expr: lvt_service_state == 2
        for: 1m
        labels: {severity: warning}
        annotations:
          summary: "{{ $labels.service_name }}@{{ $labels.service_instance }} has been DEGRADED for a minute"
          action: "lvt status --config /etc/lvt/lab.toml shows its message: typically an input stale (hardware or the unit's gateway stopped) or a unit without calibration."
      - alert: LvtUnitStale
        expr: lvt_tracker_unit_stale == 1
        for: 10s
        labels: {severity: warning}
        annotations:
          summary: "Unit {{ $labels.unit }} is stale in the tracker: its frames stopped"
          action: "Check the unit's camera gateway and its link (lvt status; on another host the network, docs/operations.md 'Several hosts'). Points are tracked with the other units meanwhile."
      - alert: LvtDeadlinesMissed
        expr: sum by (service_name, service_instance, topic) (rate(lvt_dds_status_events_total{event="deadline_missed"}[1m])) > 2
        for: 2m
        labels: {severity: warning}
        annotations:
          summary: "{{ $labels.service_name }}@{{ $labels.service_instance }} misses {{ $labels.topic }} deadlines ({{ $value | printf \"%.1f\" }}/s)"
          action: "The machine is short of CPU or the network drops packets: check the load (top) and the host's link; issue 17 in the project tracks CPU cost."
      - alert: LvtMirrorFault
        expr: lvt_mirror_fault > 0
        for: 5s
        labels: {severity: critical}
        annotations:
          summary: "Mirror of unit {{ $labels.service_instance }} in fault (1 frames stale, 2 encoder fault, 3 encoder stale): {{ $value }}"
          action: "The controller holds the mirror; check the encoder and drive of the unit, then its camera gateway."
      - alert: LvtRecorderLosing
        expr: sum by (topic) (increase(lvt_recorder_lost_total[1m])) > 0
        labels: {severity: critical}
        annotations:
          summary: "The recorder lost {{ $labels.topic }} messages in the last minute"
          action: "The recording is incomplete (its summary says where). Disk full or slow (lvt_recorder_queue_bytes growing), or the network: free space, a faster disk, or compression none."
      - alert: LvtBadInput
        expr: sum by (service_name, service_instance) (rate({__name__=~"lvt_.+_bad_input_total"}[5m])) > 1
        for: 5m
        labels: {severity: warning}
        annotations:
          summary: "{{ $labels.service_name }}@{{ $labels.service_instance }} refuses more than one input per second"
          action: "Its log names each kind once (bad input (<reason>): ...): a unit sending before its calibration, a misconfigured unit id, or a faulty driver."
      - alert: LvtErrorsLogged
        expr: sum by (service_name, service_instance) (increase(lvt_log_messages_total{level=~"error|critical"}[5m])) > 0
        labels: {severity: warning}
        annotations:
          summary: "{{ $labels.service_name }}@{{ $labels.service_instance }} logged errors"
          action: "journalctl -u lvt-<service> -p err"
      - alert: LvtCalibrationOld
        expr: (time() - lvt_tracker_unit_calibration_created_seconds) > 90 * 86400 and lvt_tracker_unit_calibration_created_seconds > 0
        labels: {severity: info}
        annotations:
          summary: "Unit {{ $labels.unit }}'s calibration is more than 90 days old"
          action: "Verify the lab (lvt verify, or the structure at known positions) and recalibrate if the errors grew."
