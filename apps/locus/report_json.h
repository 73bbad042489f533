// The JSON of each stage's report and options: one serializer per type, so
// that every subcommand writes a stage's figures the same way.
#pragma once

#include <locus/features/principal_direction_field.h>
#include <locus/features/robust_curvature_estimation.h>
#include <locus/filters/irls_outlier_removal.h>
#include <locus/filters/normal_driven_denoising.h>
#include <locus/surface/curvature_line_tracer.h>
#include <locus/surface/curvature_quad_mesher.h>
#include <locus/surface/pipeline.h>

#include <nlohmann/json.hpp>

#include <initializer_list>

namespace locus {
namespace app {

nlohmann::json toJson(const StageStatus& status);
nlohmann::json toJson(const CurvatureReport& report);
nlohmann::json toJson(const IRLSOutlierReport& report);
nlohmann::json toJson(const DenoisingReport& report);
nlohmann::json toJson(const DirectionFieldReport& report);
nlohmann::json toJson(const CurvatureLineTracerReport& report);
nlohmann::json toJson(const PipelineReport& report);
nlohmann::json toJson(const CurvatureQuadMesherReport& report);

nlohmann::json toJson(const RobustCurvatureOptions& options);
nlohmann::json toJson(const IRLSOutlierOptions& options);
nlohmann::json toJson(const CreaseTargetOptions& options);
nlohmann::json toJson(const NormalDenoisingOptions& options);
nlohmann::json toJson(const DirectionFieldOptions& options);
nlohmann::json toJson(const CurvatureLineTracerOptions& options);
nlohmann::json toJson(const PipelineOptions& options);
nlohmann::json toJson(const CurvatureQuadMesherOptions& options);

/// The command-line flag of an options field, for the messages.
struct FlagName
{
  const char* field;
  const char* flag;
};

/// \brief Throws UsageError (exit code 2) unless every check passed: the
/// message names the flag of the bad field (from `flags`) and the field.
void requireValid(const detail::OptionCheck& check,
                  std::initializer_list<FlagName> flags);

} // namespace app
} // namespace locus
