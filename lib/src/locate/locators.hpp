#pragma once
// Factories of the registered locators (one .cpp each); the registry in registry.cpp is the
// only place that lists them.

#include <circlecal/locate.hpp>

#include <memory>

namespace circlecal {

std::unique_ptr<Locator> make_centroid_locator(const LocatorOptions& options);
std::unique_ptr<Locator> make_circle_fit_locator(const LocatorOptions& options);
std::unique_ptr<Locator> make_lyvers_locator(const LocatorOptions& options);
std::unique_ptr<Locator> make_spatial_moment_locator(const LocatorOptions& options);
std::unique_ptr<Locator> make_ellipse_moment_locator(const LocatorOptions& options);
std::unique_ptr<Locator> make_edge_centroid_locator(const LocatorOptions& options);
std::unique_ptr<Locator> make_blob_locator(const LocatorOptions& options);
std::unique_ptr<Locator> make_model_fit_locator(const LocatorOptions& options);
std::unique_ptr<Locator> make_model_centroid_locator(const LocatorOptions& options);

}  // namespace circlecal
