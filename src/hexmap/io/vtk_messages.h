#pragma once
/// \file vtk_messages.h
/// \brief Internal to the readers and writers built on VTK (not part of the API): VTK's own
/// printing silenced, and its errors and warnings collected so that they become IoErrors.

#include <string>

#include <vtkCommand.h>

namespace hexmap::io::detail {

/// Collects the first error and the first warning VTK reports to it, without VTK's prefix
/// ("ERROR: In <file>, line N\n<class> (<address>): ").
class VtkMessages : public vtkCommand {
public:
    static VtkMessages* New() { return new VtkMessages; }
    void Execute(vtkObject* caller, unsigned long event, void* data) override;
    std::string error;
    std::string warning;
};

/// Makes `m` the collector of what VTK's helper objects (the XML parser, say) send to the
/// output window, on this thread, for the lifetime of the scope.
class ScopedVtkMessages {
public:
    explicit ScopedVtkMessages(VtkMessages* m);
    ~ScopedVtkMessages();
    ScopedVtkMessages(const ScopedVtkMessages&) = delete;
    ScopedVtkMessages& operator=(const ScopedVtkMessages&) = delete;

private:
    VtkMessages* previous_;
};

/// The library never prints: VTK's output window and logger are silenced (once per process),
/// their messages passed to the current ScopedVtkMessages, if any.
void silence_vtk();

} // namespace hexmap::io::detail
