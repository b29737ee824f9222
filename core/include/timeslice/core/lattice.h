// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The camera/time lattice of a take: every recorded frame is a node at
// (s, t), s the camera's place along the rig and t the frame's time on the
// take's common clock (see alignment.h). Triangulating the nodes tells, for
// any virtual sample (s, t), which images to blend with which weights, and
// which pairs of images need correspondence fields: those joined by an edge.
//
// 1-D rigs (a line or an arc: "position" or "angle_deg") are triangulated
// strip by strip: the nodes of two neighbouring cameras form one strip, and
// each strip gets its own Delaunay triangulation (OpenCV's Subdiv2D) in
// (s, t * timeScale). Every triangle then joins two neighbouring cameras,
// so no edge skips a camera, and the strips meet along the cameras'
// columns, where consecutive frames of one camera are joined (each column
// is on the hull of both of its strips). Strips whose two cameras hold one
// frame each (still views of one instant) are segments.
//
// 2-D arrays ("position: [x, y]") triangulate the cameras' positions in the
// plane (Subdiv2D, Delaunay), and fill each triangle's prism of frames with
// tetrahedra by sweeping its three columns in time order: each step adds the
// earliest next frame of the three and forms the tetrahedron of it with the
// current frame of each column. The sweep's tetrahedra fill the prism, and
// the triangulation they induce on a face between two cameras depends only
// on the time order of those two cameras' frames, so neighbouring prisms
// meet face to face. Every edge joins cameras of one spatial triangle, so
// none skips a camera.
#pragma once

#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "timeslice/core/alignment.h"
#include "timeslice/core/result.h"
#include "timeslice/core/take.h"

namespace timeslice::core {

/// \brief How a lattice is built from a take.
struct LatticeOptions {
	/// Cameras left out of the lattice (ids).
	std::vector<std::string> exclude;
	/// Scale of t against s in the triangulation, rig units per second.
	/// 0: one frame interval spans as much as one camera step (the
	/// medians of the take).
	double timeScale = 0;
};

/// \brief One camera of a lattice, ordered by its place on the rig.
struct LatticeCamera {
	std::string id;
	std::size_t takeIndex = 0; ///< Index in the take's manifest.
	/// Rig coordinate: position or angle in degrees (or the alignment's
	/// estimated place); x in 2-D.
	double s = 0;
	std::optional<double> y; ///< Second coordinate of a 2-D array.
	CameraAlignment alignment;
	std::vector<JournalRecord> frames; ///< The frames it holds, in order.
	std::vector<double> times; ///< Each frame's time on the common clock, seconds.
};

/// \brief A node of the lattice: frame \p frame of camera \p camera (indices
/// into Lattice::cameras() and LatticeCamera::frames).
struct LatticeNode {
	std::size_t camera = 0;
	std::size_t frame = 0;
};

/// \brief What a virtual sample blends: 1 to 4 nodes with weights > 0
/// summing to 1 (the barycentric coordinates of the sample in its
/// triangle, tetrahedron or segment; nodes whose weight is 0 are left out).
struct LatticeSample {
	std::vector<std::size_t> nodes; ///< Node ids (Lattice::nodeId()).
	std::vector<float> weights;
};

/// \brief The camera/time lattice of a take.
/// \context Immutable once built: safe to query from several threads.
class Lattice
{
public:
	static constexpr std::size_t kNoNode = static_cast<std::size_t>(-1);

	/// \brief Builds the lattice of \p take with the camera offsets of
	/// \p alignment (every camera with frames must have one).
	/// \retval ErrorCode::InvalidArgument An excluded camera is not in the
	///         take (the message lists the ids), or fewer than two cameras
	///         remain, or timeScale < 0.
	/// \retval ErrorCode::InvalidData The take holds no frames, a camera
	///         holds none, cameras differ in size, two cameras share a
	///         place, some cameras are placed in 2-D and others not, a
	///         camera's timestamps do not increase (the message names the
	///         camera's journal and the frame), or a 2-D rig's cameras
	///         all lie on one line.
	static Result<Lattice> build(const TakeReader &take, const TakeAlignment &alignment,
	                             const LatticeOptions &options = {});

	/// \brief 1 for lines and arcs, 2 for arrays placed in the plane.
	int dimensions() const { return dimensions_; }
	const std::vector<LatticeCamera> &cameras() const { return cameras_; }
	/// \brief Index in cameras() of camera \p id, or kNoNode.
	std::size_t cameraIndex(std::string_view id) const;
	/// \brief Rig units per second in the triangulation.
	double timeScale() const { return timeScale_; }

	std::size_t nodeCount() const { return nodes_.size(); }
	const LatticeNode &node(std::size_t id) const { return nodes_[id]; }
	/// \brief Node id of frame \p frame of camera \p camera.
	std::size_t nodeId(std::size_t camera, std::size_t frame) const
	{
		return firstNode_[camera] + frame;
	}
	/// \brief Time of node \p id on the common clock, seconds.
	double nodeTime(std::size_t id) const;
	/// \brief The frame record of node \p id.
	const JournalRecord &nodeFrame(std::size_t id) const;

	/// \brief The triangulation: triangles (3 nodes, the 4th kNoNode),
	/// tetrahedra (4) and segments (2, the rest kNoNode).
	const std::vector<std::array<std::size_t, 4>> &simplices() const { return simplices_; }

	/// \brief Every pair of nodes joined by an edge, each once, the smaller
	/// id first, sorted. Both directions' fields of a pair come from one solve.
	const std::vector<std::pair<std::size_t, std::size_t>> &edges() const { return edges_; }

	/// \brief The nodes and weights of the virtual view at rig coordinate
	/// \p s and time \p t (1-D lattices).
	/// \retval ErrorCode::InvalidArgument (s, t) is outside the lattice (the
	///         message gives the span of s and of t there), or the lattice is 2-D.
	Result<LatticeSample> locate(double s, double t) const;
	/// \brief As locate(s, t) for a 2-D lattice at (\p x, \p y).
	Result<LatticeSample> locate(double x, double y, double t) const;

	/// \brief The node nearest to (s, t) (2-D: (x, y, t)) in the
	/// triangulation's metric.
	std::size_t nearestNode(double s, double t, std::optional<double> y = std::nullopt) const;

	/// \brief The range of s (x in 2-D) the cameras span.
	std::pair<double, double> sRange() const;
	/// \brief The time span of the lattice: from the latest first frame to
	/// the earliest last frame over all cameras (where every camera has
	/// frames), seconds.
	std::pair<double, double> commonTimeRange() const;

private:
	Result<void> triangulateLine();
	Result<void> triangulatePlane();
	void collectEdges();
	Result<LatticeSample> locateInStrip(std::size_t strip, double s, double t) const;

	int dimensions_ = 1;
	double timeScale_ = 1;
	std::vector<LatticeCamera> cameras_;
	std::vector<LatticeNode> nodes_;
	std::vector<std::size_t> firstNode_;
	std::vector<std::array<std::size_t, 4>> simplices_;
	/// 1-D: the simplices of strip i (between cameras i and i + 1) are
	/// simplices_[stripBegin_[i] .. stripBegin_[i + 1]).
	std::vector<std::size_t> stripBegin_;
	/// 2-D: the spatial triangles (camera indices) and where each one's
	/// tetrahedra begin in simplices_.
	std::vector<std::array<std::size_t, 3>> spatialTriangles_;
	std::vector<std::size_t> prismBegin_;
	std::vector<std::pair<std::size_t, std::size_t>> edges_;
};

} // namespace timeslice::core
