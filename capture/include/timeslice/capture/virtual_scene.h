// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The virtual backend's world: a textured scene (procedural noise, or
// photographs) with objects moving in depth and across each other, seen by
// pinhole cameras on an arc or a line. It renders the exact image for any
// camera position and time, so it is the ground truth for space-time
// interpolation, and it tells which bytes a virtual camera delivers for any
// frame number.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "timeslice/capture/source.h"

namespace timeslice::capture {

/// \brief How cameras are placed along a virtual rig.
enum class RigLayout {
	Arc, ///< On a circle around a pivot, each looking at the pivot.
	Line, ///< On a straight line (world x), all looking along +z.
};

/// \brief Flashes of light on the scene clock: each one a box pulse that
/// multiplies the scene's light by (1 + gain) while it is on.
///
/// A camera integrates the light over its exposure window [t - e/2, t + e/2]
/// around the frame's time t, so a frame sees the fraction
/// f = (time the window overlaps the pulses) / e of the flash and its pixels
/// are multiplied by (1 + gain f) (then rounded and clamped to 255): a frame
/// that straddles an edge of the flash is partly bright, as a real sensor's
/// is. Pulses that overlap add their light.
struct VirtualFlash {
	std::vector<double> onsetsS; ///< Start of each flash, seconds on the scene clock.
	double durationS = 0.060; ///< Length of each flash, seconds (> 0).
	double gain = 0.5; ///< Light added while a flash is on, relative to the scene's.

	/// \brief The fraction f of the exposure window of length \p exposureS
	/// centred on \p timeS that the flashes light (the sum over pulses; 0
	/// without flashes). \p exposureS = 0 samples the instant \p timeS
	/// (1 inside a pulse [onset, onset + duration), else 0).
	double litFraction(double timeS, double exposureS) const;
};

/// \brief Scene settings; the same seed gives the same scene in every camera.
struct VirtualSceneOptions {
	std::uint64_t seed = 7; ///< Textures and motion.
	int objects = 4; ///< Textured panels moving in front of the background (0..8).
	VirtualFlash flash; ///< Flashes of light (none by default).
	/// Photographs (any file cv::imdecode reads) that texture the scene
	/// instead of procedural noise: the background shows the first, panel k
	/// the ((k + 1) mod n)-th of the n files (see VirtualScene for the
	/// scale). Empty (the default): procedural textures. Paths are used as
	/// given (relative ones from the working directory).
	std::vector<std::string> textureFiles;
};

/// \brief The photographs of the "opencv-doc" texture set: nine photos that
/// Debian's opencv-doc package installs in /usr/share/doc/opencv-doc/examples/data
/// (building.jpg for the background, then baboon, fruits, butterfly, board,
/// home, aero1, messi5 and squirrel_cls for panels 0..7), as full paths.
/// \context Thread-safe.
std::vector<std::string> openCvDocTextures();

/// \brief A viewpoint on the rig. World frame: metres, x right, y down, z
/// forward; camera 0 of a rig sits at the origin looking along +z.
struct VirtualView {
	RigLayout layout = RigLayout::Arc;
	double position = 0; ///< Rig coordinate s (camera index, may be fractional).
	std::optional<double> angleDeg; ///< Arc angle; overrides position * stepDeg.
	double stepDeg = 5; ///< Arc: degrees between neighbouring indices.
	double radiusM = 4; ///< Arc: distance from the camera to the pivot.
	double spacingM = 0.1; ///< Line: metres between neighbouring indices.
	cv::Size size { 640, 480 }; ///< Image size in pixels; focal length = width.
	double brightness = 1; ///< Exposure x gain relative to the nominal 10 ms, 0 dB.
	/// Length (seconds) of the exposure window centred on the frame's time
	/// over which the scene's flashes are integrated; 0 samples the instant.
	double exposureS = 0;

	/// \brief Rotation camFromWorld and centre (in world) of this view.
	void pose(cv::Matx33d &camFromWorld, cv::Vec3d &centreInWorld) const;
};

/// \brief What VirtualScene::render() keeps between calls for one camera:
/// the static background as that camera sees it, in BGR and in the output
/// format, so a frame costs only the moving panels. Results are identical
/// with or without a warm cache.
/// \context Not thread-safe: one per camera (rendering thread).
class VirtualRenderCache
{
private:
	friend class VirtualScene;
	bool valid_ = false;
	VirtualView view_;
	PixelFormat format_ = PixelFormat::Bgr8;
	cv::Mat bgr_; ///< Working image.
	cv::Mat backgroundBgr_;
	std::vector<std::uint8_t> backgroundOut_;
};

/// \brief A generated scene (immutable once built; thread-safe to render).
///
/// The background is a plane 28 x 16 m at z = 10 m, its texture 2048 x 1170
/// texels (73 per metre); the panels are 0.7-1.2 m wide, at depths of about
/// 2-8 m. Their motion depends on the seed and the object count only, their
/// textures on the seed or on the options' photographs:
///
/// - Procedural (no textureFiles): smooth colour noise with sharp shapes.
/// - Photographs: no photo is ever enlarged into a texture, since enlarging
///   adds no detail. The background shows the first photo at one photo
///   pixel per texel (73 per metre; a photo larger than the whole plane in
///   both directions is first shrunk to cover it), centred, and mirrored
///   about its edges to fill the rest of the plane. Camera 0 of a view W
///   pixels wide sees W / 10 pixels per metre there: a 1920-pixel view
///   enlarges the photo 2.6 times, as it does the procedural texture, and
///   a 16:9 one sees 731 x 411 of its texels (most of an 868 x 600 photo;
///   cameras turned along an arc see its mirror image beyond). Panel k shows
///   photo (k + 1) mod n, cropped about its centre to the panel's aspect
///   (not distorted) at its own resolution (shrunk only when longer than
///   1024 pixels), with a bright frame as a procedural panel has, so its
///   silhouette and occlusions stay visible.
///
/// Photo textures are sampled from a Gaussian pyramid (cv::pyrDown): each
/// plane is drawn from the level whose texels come nearest one image pixel
/// at the centre of its footprint, so a photo seen from afar is filtered
/// as a camera's pixels would average it instead of aliasing. Procedural
/// textures have one level and render exactly as they always have.
class VirtualScene
{
public:
	/// \brief Builds (or reuses) the scene's textures and keeps the
	/// options' flashes; as create(), for options whose texture files
	/// are known to load.
	///
	/// Scenes are shared by every VirtualScene of the process built from
	/// the same seed, object count and texture files' contents (a file
	/// changed on disk makes a new scene).
	/// \pre Every options.textureFiles entry is an image that loads: the
	///      constructor has no way to report one that does not and aborts
	///      the process with its name (create() returns the error).
	explicit VirtualScene(const VirtualSceneOptions &options);

	/// \brief Builds (or reuses) the scene, loading its texture files.
	/// \retval ErrorCode::NotFound A texture file does not exist or cannot
	///         be opened; the message names it.
	/// \retval ErrorCode::IoError Reading a texture file failed part-way;
	///         the message names it.
	/// \retval ErrorCode::InvalidData A texture file is not an image
	///         OpenCV decodes; the message names it.
	static Result<VirtualScene> create(const VirtualSceneOptions &options);

	/// \brief The exact BGR8 image seen from \p view at scene time \p timeS
	/// (seconds): without the scene's flashes (the ground truth of the
	/// geometry, for interpolation), or, when \p withFlash, lit as render()
	/// lights it over view.exposureS.
	cv::Mat renderBgr(const VirtualView &view, double timeS, bool withFlash = false) const;

	/// \brief Renders into \p out (frameBytes(format, view.size) bytes) in
	/// \p format. Bayer is sampled from the BGR image per site (RGGB), grey
	/// is OpenCV's BGR2GRAY; exposure (view.brightness) scales each sample,
	/// and so does the flash, by 1 + gain f with f =
	/// flash.litFraction(timeS, view.exposureS) (see VirtualFlash). A frame
	/// with f = 0 is byte-identical to the scene without flashes.
	/// \param[in,out] cache Reused state of this camera (see VirtualRenderCache);
	///                  it never holds a flash, so results are the same with
	///                  or without a warm cache.
	void render(const VirtualView &view, double timeS, PixelFormat format, std::uint8_t *out,
	            VirtualRenderCache &cache) const;

	/// \brief The flashes this scene was built with.
	const VirtualFlash &flash() const;

	/// \brief Number of moving objects.
	int objectCount() const;
	/// \brief Centre of object \p index in world coordinates at time \p timeS.
	cv::Vec3d objectCentre(int index, double timeS) const;

	struct Data;

private:
	VirtualScene(std::shared_ptr<const Data> data, VirtualFlash flash);

	/// Renders with the light multiplied by 1 + \p flashGain (0: none).
	void renderLit(const VirtualView &view, double timeS, PixelFormat format, std::uint8_t *out,
	               VirtualRenderCache &cache, double flashGain) const;

	std::shared_ptr<const Data> data_;
	VirtualFlash flash_;
};

/// \brief Frame timing of a virtual camera: frame n is exposed at
/// t(n) = startOffsetS + n / rate + jitter(n), jitter uniform in
/// [-jitterS, +jitterS], from a hash of (seed, n), so any frame's time is
/// known without producing the frames before it.
struct VirtualTiming {
	double startOffsetS = 0;
	double rate = 30;
	double jitterS = 0;
	std::uint64_t seed = 1;

	/// \brief Scene time of frame \p sequence, seconds.
	double timeOf(std::uint64_t sequence) const;
	/// \brief Device timestamp of frame \p sequence: round(timeOf * 1e9).
	std::int64_t deviceNsOf(std::uint64_t sequence) const;
};

/// \brief A virtual camera's settings, read from a CameraConfig.
///
/// Options (rig "options:"): seed, objects, layout (arc | line), step_deg,
/// radius_m, spacing_m, start_offset_ms, jitter_us, paced (true | false:
/// deliver frames at their timestamps or as fast as possible), fail_after
/// (frames; then the camera reports itself lost), skip_every (frames; the
/// device skips one sequence number after every so many), buffers (frames
/// a paced camera holds for a late host, like a driver's buffer queue;
/// default 4: a frame later than that is skipped), flash (onset times in
/// ms on the scene clock, one number or a comma-separated list such as
/// "500, 1520.5", optionally in brackets), flash_ms (length of each flash,
/// default 60), flash_gain (light added while a flash is on, relative to the
/// scene's, default 0.5; see VirtualFlash), textures (photographs for the
/// background and panels instead of procedural noise: a comma-separated list
/// of image files such as "a.jpg, b.jpg", optionally in brackets, in which
/// the word opencv-doc stands for openCvDocTextures(); see VirtualScene).
///
/// A camera's exposure window, over which it integrates the flashes
/// (view.exposureS), is its exposure_us when set, else the whole frame
/// interval 1 / rate (an open shutter), centred on each frame's time, which
/// is also its device timestamp.
struct VirtualCameraSettings {
	VirtualSceneOptions scene;
	VirtualView view;
	VirtualTiming timing;
	PixelFormat format = PixelFormat::Bgr8;
	bool paced = true;
	std::uint64_t failAfter = 0; ///< 0: never.
	std::uint64_t skipEvery = 0; ///< 0: never.
	std::uint64_t buffers = 4; ///< Frames held for a late host (paced only).

	/// \brief The sequence number of the \p index-th delivered frame.
	std::uint64_t sequenceOf(std::uint64_t index) const;
};

/// \brief Reads the virtual options of \p config (texture files are checked
/// to exist; they are decoded when the scene is built).
/// \retval ErrorCode::InvalidArgument An option is unknown, not a number,
///         or out of range; the message names it with its rig-file location.
/// \retval ErrorCode::NotFound A texture file does not exist; the message
///         names it, the camera and the option's rig-file location.
Result<VirtualCameraSettings> virtualSettings(const CameraConfig &config);

/// \brief The scene of camera \p config, built from \p options (its
/// settings' scene, see virtualSettings()): VirtualScene::create(), with
/// the camera and the rig-file location of its textures option in the
/// message of an error.
/// \retval ErrorCode::NotFound, ErrorCode::IoError, ErrorCode::InvalidData As
///         VirtualScene::create().
Result<VirtualScene> virtualScene(const CameraConfig &config, const VirtualSceneOptions &options);

/// \brief The exact bytes a virtual camera configured by \p config
/// delivers as frame \p sequence (for checking recordings bit-exactly).
/// \retval ErrorCode::InvalidArgument, ErrorCode::NotFound As virtualSettings().
/// \retval ErrorCode::NotFound, ErrorCode::IoError, ErrorCode::InvalidData A
///         texture file cannot be read or decoded (see VirtualScene::create());
///         the message names it and the camera.
Result<std::vector<std::uint8_t>> virtualFrameBytes(const CameraConfig &config,
                                                    std::uint64_t sequence);

} // namespace timeslice::capture
