# SPDX-License-Identifier: GPL-3.0-or-later
# libfluxcal-device: the device back-ends, beside the core so that the core
# stays free of libusb and hidapi. The same ABI rules as libfluxcal: one
# export macro, hidden visibility, a version script, its own SOVERSION and
# an abidiff baseline (abi/libfluxcal-device.abi).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0>=1.0.22)
# hidapi is loaded at run time (either of its builds); only its header is needed here.
pkg_check_modules(HIDAPI REQUIRED hidapi-hidraw>=0.10)
find_package(ZLIB REQUIRED)

set(FLUXCAL_DEVICE_SOVERSION 1)
set(FLUXCAL_DEVICE_ABI_VERSION 1.4.0)
set(FLUXCAL_DEVICE_PUBLIC_HEADERS
  ${PROJECT_SOURCE_DIR}/include/fluxcal/device.h
  ${PROJECT_SOURCE_DIR}/include/fluxcal/device_export.h)
set(FLUXCAL_DEVICE_PUBLIC_HEADERS ${FLUXCAL_DEVICE_PUBLIC_HEADERS} PARENT_SCOPE)

# The decoders of what devices send (frames, report descriptors): built
# alone too, for the unit tests, the fuzzers and the corpus replay (fuzz/).
# Numbers and lines are common/'s.
add_library(fluxcal_device_decoders STATIC usb_frame.c hid_descriptor.c)
set_target_properties(fluxcal_device_decoders PROPERTIES POSITION_INDEPENDENT_CODE ON
  C_VISIBILITY_PRESET hidden)
target_compile_definitions(fluxcal_device_decoders PRIVATE _DEFAULT_SOURCE)
target_include_directories(fluxcal_device_decoders PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
  ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(fluxcal_device_decoders PUBLIC ZLIB::ZLIB m)

set(FLUXCAL_DEVICE_MAP ${CMAKE_CURRENT_SOURCE_DIR}/libfluxcal-device.map)
add_library(fluxcal-device SHARED
  device.c sim.c file.c serial.c usb.c hid.c)
set_target_properties(fluxcal-device PROPERTIES
  VERSION ${FLUXCAL_DEVICE_ABI_VERSION}
  SOVERSION ${FLUXCAL_DEVICE_SOVERSION}
  C_VISIBILITY_PRESET hidden
  LINK_DEPENDS ${FLUXCAL_DEVICE_MAP})
target_link_options(fluxcal-device PRIVATE
  "LINKER:--version-script=${FLUXCAL_DEVICE_MAP}" "LINKER:--no-undefined")
# POSIX 2008 and the Linux termios rates above 38400 baud.
target_compile_definitions(fluxcal-device PRIVATE _DEFAULT_SOURCE)
target_include_directories(fluxcal-device PRIVATE ${PROJECT_SOURCE_DIR}/common
  ${HIDAPI_INCLUDE_DIRS})
target_include_directories(fluxcal-device PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(fluxcal-device PRIVATE fluxcal fluxcal_device_decoders fluxcal_text
  PkgConfig::LIBUSB
  ${CMAKE_DL_LIBS} m)
set_target_properties(fluxcal-device PROPERTIES EXPORT_NAME device)
add_library(fluxcal::device ALIAS fluxcal-device)

install(FILES ${FLUXCAL_DEVICE_PUBLIC_HEADERS} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/fluxcal)
install(TARGETS fluxcal-device EXPORT fluxcalTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
file(RELATIVE_PATH FLUXCAL_PC_TO_PREFIX
  ${CMAKE_INSTALL_FULL_LIBDIR}/pkgconfig ${CMAKE_INSTALL_PREFIX})
configure_file(fluxcal-device.pc.in ${CMAKE_CURRENT_BINARY_DIR}/fluxcal-device.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/fluxcal-device.pc
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
