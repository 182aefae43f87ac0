#!/bin/sh
# Tells the host (serial console) when the service is up, then what it reports.
systemctl is-system-running --wait >/dev/null 2>&1 || true
echo "VMTEST: system $(systemctl is-system-running)" > /dev/ttyS0
for i in $(seq 1 120); do
  if systemctl show -p StatusText eriface | grep -q .; then :; fi
  if journalctl -u eriface -o cat | grep -q "source v4l2"; then break; fi
  sleep 1
done
echo "VMTEST: eriface $(systemctl show -p ActiveState --value eriface) status '$(systemctl show -p StatusText --value eriface)'" > /dev/ttyS0
sleep 20
echo "VMTEST: screen" > /dev/ttyS0
sleep 5
journalctl -u eriface -o cat --no-pager | tail -20 | sed 's/^/VMTEST: journal: /' > /dev/ttyS0
echo "VMTEST: done" > /dev/ttyS0
