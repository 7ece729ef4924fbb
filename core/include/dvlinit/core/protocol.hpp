#pragma once
/// The vocabulary every layer shares (docs/PROTOCOL.md): one home for the names that files and
/// reports carry, so that a writer and its reader cannot drift apart.
namespace dvlinit {

/// Protocol version written into, and required from, every pack, model, report, estimate and
/// simulated trajectory's metadata (PROTOCOL, first line).
inline constexpr const char* kProtocol = "dvlinit-akit-v1";

}  // namespace dvlinit
