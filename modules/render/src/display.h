// Internal to modules/render: the X display and the OpenGL driver's lifetime.
#pragma once

namespace locus {
namespace render {
namespace detail {

/// Marks every OpenGL driver module loaded in the process (Mesa's
/// `*_dri.so`, `libgallium*`) as never unloaded. Called after a render in
/// AddressSanitizer builds only: libGLX_mesa unloads the driver when the last
/// context goes, taking with it the globals that still point at the driver's
/// one-time allocations, and LeakSanitizer then reports those as leaks from an
/// unknown module (docs/reliability.md). Does nothing when no driver is loaded.
void keepDriverMapped();

} // namespace detail
} // namespace render
} // namespace locus
