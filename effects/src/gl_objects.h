// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#pragma once

// Move-only owners of GL objects and the GL renderer's helpers for making
// them (gl_renderer.cpp). Each needs a current OpenGL 3.3 core context.

#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <GL/glcorearb.h>
#include <opencv2/core.hpp>

#include "timeslice/core/result.h"

namespace timeslice::effects::gl_detail {

/// Move-only owner of one GL object name.
template <void (*Delete)(GLuint)> class GlObject
{
public:
	GlObject() = default;
	explicit GlObject(GLuint name) : name_(name) {}
	GlObject(GlObject &&other) noexcept : name_(std::exchange(other.name_, 0)) {}
	GlObject &operator=(GlObject &&other) noexcept
	{
		if (this != &other) {
			reset();
			name_ = std::exchange(other.name_, 0);
		}
		return *this;
	}
	~GlObject() { reset(); }
	GlObject(const GlObject &) = delete;
	GlObject &operator=(const GlObject &) = delete;

	GLuint get() const { return name_; }
	void reset()
	{
		if (name_)
			Delete(name_);
		name_ = 0;
	}

private:
	GLuint name_ = 0;
};

void deleteTexture(GLuint n);
void deleteBuffer(GLuint n);
void deleteFramebuffer(GLuint n);
void deleteRenderbuffer(GLuint n);
void deleteVertexArray(GLuint n);
void deleteProgram(GLuint n);
void deleteShader(GLuint n);

using Texture = GlObject<deleteTexture>;
using Buffer = GlObject<deleteBuffer>;
using Framebuffer = GlObject<deleteFramebuffer>;
using Renderbuffer = GlObject<deleteRenderbuffer>;
using VertexArray = GlObject<deleteVertexArray>;
using Program = GlObject<deleteProgram>;
using Shader = GlObject<deleteShader>;

/// Collects every pending GL error; an empty result means none.
std::optional<core::Error> glFailure(const std::string &where);

/// Compiles the embedded shader \p name with \p defines ("#define X 1\n"
/// lines) after its #version line.
core::Result<Shader> compileShader(GLenum type, const std::string &name,
                                   const std::string &defines = {});

/// Compiles \p vertex and \p fragment (embedded shader names, the
/// fragment shader with \p fragmentDefines) and links them.
core::Result<Program> linkProgram(const std::string &vertex, const std::string &fragment,
                                  const std::string &fragmentDefines = {});

/// A 2-D texture of \p size, clamped at the edges, one mip level, filled
/// from \p data (or left undefined where it is null).
Texture makeTexture(GLint internalFormat, cv::Size size, GLenum format, GLenum type,
                    const void *data, GLint filter = GL_NEAREST);

/// An input texture that keeps its storage from one input to the next: an
/// upload of the size and internal format it already has replaces the texels
/// (glTexSubImage2D) rather than making a new texture. Software GL allocates
/// a new texture's memory afresh and faults it in page by page, which at
/// 1080p costs more than the copy itself (a float field: about 110 ms
/// against 4 on the development machine).
class InputTexture
{
public:
	GLuint get() const { return texture_.get(); }
	void reset()
	{
		texture_.reset();
		size_ = cv::Size();
		internalFormat_ = 0;
	}

	/// Uploads a continuous copy of \p m (rows tightly packed, alignment 1).
	void upload(const cv::Mat &m, GLint internalFormat, GLenum format, GLenum type)
	{
		const cv::Mat packed = m.isContinuous() ? m : m.clone();
		glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
		glPixelStorei(GL_UNPACK_ROW_LENGTH, 0);
		if (texture_.get() && size_ == packed.size() && internalFormat_ == internalFormat) {
			glBindTexture(GL_TEXTURE_2D, texture_.get());
			glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, packed.cols, packed.rows, format,
			                type, packed.data);
			return;
		}
		texture_ = makeTexture(internalFormat, packed.size(), format, type, packed.data);
		size_ = packed.size();
		internalFormat_ = internalFormat;
	}

private:
	Texture texture_;
	cv::Size size_;
	GLint internalFormat_ = 0;
};

/// An image's triangle list, kept from one input to the next as the
/// textures are: a list that fits the storage the buffer has replaces its
/// start (glBufferSubData).
class IndexBuffer
{
public:
	GLuint get() const { return buffer_.get(); }
	std::size_t count() const { return count_; }
	void reset()
	{
		buffer_.reset();
		capacity_ = 0;
		count_ = 0;
	}

	/// Into the GL_ELEMENT_ARRAY_BUFFER binding of the bound vertex array.
	void upload(const std::vector<uint32_t> &indices)
	{
		if (!buffer_.get()) {
			GLuint name = 0;
			glGenBuffers(1, &name);
			buffer_ = Buffer(name);
			capacity_ = 0;
		}
		const std::size_t bytes = indices.size() * sizeof(uint32_t);
		glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, buffer_.get());
		if (bytes <= capacity_) {
			glBufferSubData(GL_ELEMENT_ARRAY_BUFFER, 0, GLsizeiptr(bytes),
			                indices.data());
		} else {
			glBufferData(GL_ELEMENT_ARRAY_BUFFER, GLsizeiptr(bytes), indices.data(),
			             GL_STATIC_DRAW);
			capacity_ = bytes;
		}
		count_ = indices.size();
	}

private:
	Buffer buffer_;
	std::size_t capacity_ = 0; ///< bytes
	std::size_t count_ = 0; ///< indices of the current list
};

/// A framebuffer with the 2-D textures \p colours as attachments 0, 1, ...
/// and \p depth.
Framebuffer makeFramebuffer(std::initializer_list<GLuint> colours, GLuint depth = 0);

} // namespace timeslice::effects::gl_detail
