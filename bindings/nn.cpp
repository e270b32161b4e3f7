#include <pybind11/stl.h>

#include "advplan/nn/discriminator_network.hpp"
#include "numpy_io.hpp"

namespace py = pybind11;
using namespace advplan;
using namespace advplan::bindings;

void bind_nn(py::module_& m) {
  py::class_<DiscriminatorNetwork, std::shared_ptr<DiscriminatorNetwork>>(m, "DiscriminatorNetwork", R"doc(
The discriminator exported by advplan.discriminator.export_discriminator, evaluated in C++ (float32).
)doc")
      .def_static(
          "load", [](const std::string& path) { return std::make_shared<DiscriminatorNetwork>(DiscriminatorNetwork::load(path)); },
          py::arg("path"), "Read a safetensors file; errors name the file and the tensor.")
      .def_property_readonly("samples", &DiscriminatorNetwork::samples)
      .def_property_readonly("width", &DiscriminatorNetwork::width)
      .def_property_readonly("metadata", &DiscriminatorNetwork::metadata)
      .def_property_readonly("multiply_adds", &DiscriminatorNetwork::multiply_adds, "Multiply-adds of one evaluation.")
      .def_property_readonly_static(
          "available_kernels", [](py::object) { return DiscriminatorNetwork::available_kernels(); },
          "Convolution kernels this CPU runs, fastest first (v4 AVX-512, v3 AVX2, v2 SSE4.2); all give the same bits.")
      .def_property(
          "kernel", &DiscriminatorNetwork::kernel,
          [](DiscriminatorNetwork& net, const std::string& name) {
            try {
              net.use_kernel(name);
            } catch (const std::invalid_argument& error) {
              throw py::value_error(error.what());
            }
          },
          "The convolution kernel in use (the fastest by default).")
      .def(
          "forward",
          [](const DiscriminatorNetwork& net, const py::array_t<float, py::array::c_style | py::array::forcecast>& inputs) {
            const std::string expected = "(B, " + std::to_string(net.samples()) + ", " + std::to_string(net.width()) + ")";
            if (inputs.ndim() != 3 || inputs.shape(1) != net.samples() || inputs.shape(2) != net.width()) {
              shape_error("inputs", expected, inputs);
            }
            py::array_t<float> logits(inputs.shape(0));
            float* out = logits.mutable_data();
            const float* in = inputs.data();
            const int batch = static_cast<int>(inputs.shape(0));
            {
              py::gil_scoped_release release;
              net.forward(in, batch, out);
            }
            return logits;
          },
          py::arg("inputs"), "Logits (B,) of encodings (B, samples, width); float32.");
}
