#include "hexmap/io/vtk_messages.h"

#include <mutex>

#include <vtkLogger.h>
#include <vtkNew.h>
#include <vtkOutputWindow.h>

namespace hexmap::io::detail {

namespace {

/// The collector of the VTK call running on this thread, if any.
thread_local VtkMessages* current = nullptr;

/// Passes what VTK sends to its output window on to the current collector.
class WindowForwarder : public vtkCommand {
public:
    static WindowForwarder* New() { return new WindowForwarder; }
    void Execute(vtkObject* caller, unsigned long event, void* data) override
    {
        if (current)
            current->Execute(caller, event, data);
    }
};

} // namespace

void VtkMessages::Execute(vtkObject*, unsigned long event, void* data)
{
    const char* msg = static_cast<const char*>(data);
    std::string text = msg ? msg : "unknown error";
    while (!text.empty() && (text.back() == '\n' || text.back() == ' '))
        text.pop_back();
    if (const auto p = text.rfind("): "); p != std::string::npos)
        text.erase(0, p + 3);
    if (event == vtkCommand::ErrorEvent && error.empty())
        error = text;
    else if (event == vtkCommand::WarningEvent && warning.empty())
        warning = text;
}

ScopedVtkMessages::ScopedVtkMessages(VtkMessages* m) : previous_(current) { current = m; }
ScopedVtkMessages::~ScopedVtkMessages() { current = previous_; }

void silence_vtk()
{
    static std::once_flag once;
    std::call_once(once, [] {
        vtkLogger::SetStderrVerbosity(vtkLogger::VERBOSITY_OFF);
        vtkOutputWindow* w = vtkOutputWindow::GetInstance();
        w->SetDisplayMode(vtkOutputWindow::NEVER);
        vtkNew<WindowForwarder> forward;
        w->AddObserver(vtkCommand::ErrorEvent, forward);
        w->AddObserver(vtkCommand::WarningEvent, forward);
    });
}

} // namespace hexmap::io::detail
