# FEIG ISO-Host RFID reader: pure codec, serial/TCP/USB transports, the driver.
set(TLSBIM_DEVICES_RFID_SOURCES
  src/rfid/iso_host.cpp
  src/rfid/iso_host_commands.cpp
  src/rfid/fd_io.cpp
  src/rfid/serial_transport.cpp
  src/rfid/tcp_transport.cpp
  src/rfid/usb_transport.cpp
  src/rfid/rfid_reader.cpp)

# libusb-1.0 (Debian: libusb-1.0-0-dev); header <libusb-1.0/libusb.h>.
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(TLSBIM_LIBUSB QUIET GLOBAL IMPORTED_TARGET libusb-1.0)
endif()
if(TARGET PkgConfig::TLSBIM_LIBUSB)
  list(APPEND TLSBIM_DEVICES_PRIVATE_LIBS PkgConfig::TLSBIM_LIBUSB)
else()
  find_library(TLSBIM_LIBUSB_LIBRARY NAMES usb-1.0 REQUIRED)
  list(APPEND TLSBIM_DEVICES_PRIVATE_LIBS ${TLSBIM_LIBUSB_LIBRARY})
endif()
