#!/bin/sh
# Makes the Pi's USB-C port a USB serial device (CDC ACM) through configfs, so
# the laptop sees /dev/ttyACM0 and the Pi sees /dev/ttyGS0.
#   usb-gadget.sh up | down
# Needs dtoverlay=dwc2,dr_mode=peripheral in /boot/firmware/config.txt and
# the libcomposite module (see the README, "Running on a Raspberry Pi").
# VID:PID 1d6b:0104 is the Linux Foundation's "Multifunction Composite
# Gadget" ID, meant for exactly this; a product should use its own VID:PID
# (set DOTCAL_VID / DOTCAL_PID) and a udev rule to match it.
set -eu
VID=${DOTCAL_VID:-0x1d6b}
PID=${DOTCAL_PID:-0x0104}
G=/sys/kernel/config/usb_gadget/dotcal

serial=$(tr -d '\0' </proc/device-tree/serial-number 2>/dev/null || echo 0)

up() {
  modprobe libcomposite
  mountpoint -q /sys/kernel/config || mount -t configfs none /sys/kernel/config
  if [ -d "$G" ] && [ -n "$(cat "$G/UDC" 2>/dev/null)" ]; then
    echo "usb-gadget: already bound to $(cat "$G/UDC")"; return 0
  fi
  mkdir -p "$G"
  echo "$VID" >"$G/idVendor"
  echo "$PID" >"$G/idProduct"
  echo 0x0100 >"$G/bcdDevice"
  echo 0x0200 >"$G/bcdUSB"
  # Composite with IAD, so Windows and macOS bind their ACM drivers too.
  echo 0xEF >"$G/bDeviceClass"
  echo 0x02 >"$G/bDeviceSubClass"
  echo 0x01 >"$G/bDeviceProtocol"
  mkdir -p "$G/strings/0x409"
  echo "dotcal" >"$G/strings/0x409/manufacturer"
  echo "dotcal camera" >"$G/strings/0x409/product"
  echo "$serial" >"$G/strings/0x409/serialnumber"
  mkdir -p "$G/configs/c.1/strings/0x409"
  echo "ACM" >"$G/configs/c.1/strings/0x409/configuration"
  echo 250 >"$G/configs/c.1/MaxPower"
  mkdir -p "$G/functions/acm.usb0"
  [ -e "$G/configs/c.1/acm.usb0" ] || ln -s "$G/functions/acm.usb0" "$G/configs/c.1/"
  udc=$(ls /sys/class/udc | head -n 1)
  if [ -z "$udc" ]; then
    echo "usb-gadget: no USB device controller; check dtoverlay=dwc2,dr_mode=peripheral in config.txt and reboot" >&2
    exit 1
  fi
  echo "$udc" >"$G/UDC"
  echo "usb-gadget: $VID:$PID bound to $udc; /dev/ttyGS0 is the host link"
}

down() {
  [ -d "$G" ] || return 0
  echo "" >"$G/UDC" 2>/dev/null || true
  rm -f "$G/configs/c.1/acm.usb0"
  rmdir "$G/configs/c.1/strings/0x409" "$G/configs/c.1" "$G/functions/acm.usb0" \
    "$G/strings/0x409" "$G" 2>/dev/null || true
}

case "${1:-up}" in
  up) up ;;
  down) down ;;
  *) echo "usage: $0 up|down" >&2; exit 2 ;;
esac
