// A frame's command buffer: the images made ready (the rectangle started from the kept backdrop),
// the meshes and the backdrop drawn, the resolve, the Y'CbCr planes and the readback.
#include <algorithm>
#include <vector>

#include "renderer/renderer_impl.h"

namespace prosody::render {

VkImageMemoryBarrier2 Renderer::Impl::depthBarrier() const {
  const auto depthStages = VK_PIPELINE_STAGE_2_EARLY_FRAGMENT_TESTS_BIT | VK_PIPELINE_STAGE_2_LATE_FRAGMENT_TESTS_BIT;
  return imageBarrier(depth.image, VK_IMAGE_ASPECT_DEPTH_BIT, depthStages, VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT,
                      VK_IMAGE_LAYOUT_UNDEFINED, depthStages,
                      VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_READ_BIT | VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT,
                      VK_IMAGE_LAYOUT_DEPTH_ATTACHMENT_OPTIMAL);
}

VkRenderingAttachmentInfo Renderer::Impl::depthClearedAttachment(VkAttachmentStoreOp store) const {
  VkRenderingAttachmentInfo a{VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO};
  a.imageView = depth.view;
  a.imageLayout = VK_IMAGE_LAYOUT_DEPTH_ATTACHMENT_OPTIMAL;
  a.loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR;
  a.storeOp = store;
  a.clearValue.depthStencil = {1.0f, 0};
  return a;
}

// Begins rendering into rect with the frame's viewport, scissor and descriptor set bound.
void Renderer::Impl::beginRendering(const Slot& slot, const VkRect2D& rect, const VkRenderingAttachmentInfo& color, const VkRenderingAttachmentInfo& depthAttachment) {
  VkRenderingInfo rendering{VK_STRUCTURE_TYPE_RENDERING_INFO};
  rendering.renderArea = rect;
  rendering.layerCount = 1;
  rendering.colorAttachmentCount = 1;
  rendering.pColorAttachments = &color;
  rendering.pDepthAttachment = &depthAttachment;
  VkCommandBuffer cmd = slot.cmd;
  vkCmdBeginRendering(cmd, &rendering);
  const VkViewport viewport{0.0f, float(options.height), float(options.width), -float(options.height), 0.0f, 1.0f};
  vkCmdSetViewport(cmd, 0, 1, &viewport);
  vkCmdSetScissor(cmd, 0, 1, &rect);
  vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, pipelines.layout, PROSODY_SET_FRAME, 1, &slot.frameSet, 0, nullptr);
}

void Renderer::Impl::drawBackdrop(VkCommandBuffer cmd) {
  vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, pipelines.backdrop);
  vkCmdSetCullMode(cmd, VK_CULL_MODE_NONE);
  vkCmdDraw(cmd, 3, 1, 0, 0);
}

// The backdrop alone over the whole image, into backdropImage, left ready to be copied from. Its
// samples are those the in-pass backdrop gives every sample no mesh covers: the shader runs once
// per pixel either way, and the meshes drawn over it replace or blend with them as they would.
void Renderer::Impl::recordBackdropImage(const Slot& slot) {
  VkCommandBuffer cmd = slot.cmd;
  const auto colorStage = VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT;
  const std::array<VkImageMemoryBarrier2, 2> toDraw{
      imageBarrier(backdropImage.image, VK_IMAGE_ASPECT_COLOR_BIT, VK_PIPELINE_STAGE_2_COPY_BIT, 0, VK_IMAGE_LAYOUT_UNDEFINED,
                   colorStage, VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL),
      depthBarrier()};
  pipelineBarrier(cmd, toDraw.data(), static_cast<uint32_t>(toDraw.size()));
  VkRenderingAttachmentInfo color{VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO};
  color.imageView = pipelines.encodes() ? backdropImage.rawView : backdropImage.view;
  color.imageLayout = VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL;
  color.loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR;
  color.storeOp = VK_ATTACHMENT_STORE_OP_STORE;
  color.clearValue.color = {{0.0f, 0.0f, 0.0f, 1.0f}};
  beginRendering(slot, {{0, 0}, {options.width, options.height}}, color, depthClearedAttachment());
  drawBackdrop(cmd);
  vkCmdEndRendering(cmd);
  const VkImageMemoryBarrier2 toCopy = imageBarrier(backdropImage.image, VK_IMAGE_ASPECT_COLOR_BIT, colorStage,
                                                    VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL,
                                                    VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_READ_BIT,
                                                    VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL);
  pipelineBarrier(cmd, &toCopy, 1);
}

// The frame's Y'CbCr planes over the blocks of 8x2 pixels that hold `area` (the rest of the planes
// buffer is the slot's last frame's, like the rest of its image): the resolved image goes to
// planesReadLayout() for yuv420.comp, whose writes are made visible to the host.
void Renderer::Impl::recordPlanes(const Slot& slot, const PixelRect& area, VkPipelineStageFlags2 resolvedBy, VkAccessFlags2 resolvedWrite,
                  VkImageLayout resolvedNow) {
  VkCommandBuffer cmd = slot.cmd;
  const VkImageMemoryBarrier2 toRead = imageBarrier(slot.resolved.image, VK_IMAGE_ASPECT_COLOR_BIT, resolvedBy, resolvedWrite, resolvedNow,
                                                    VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_SAMPLED_READ_BIT,
                                                    planesReadLayout());
  pipelineBarrier(cmd, &toRead, 1);
  const PlaneLayout layout = planeLayout();
  gpu::PlanesConstants pc{};
  pc.originX = area.x0 & ~7u;
  pc.originY = area.y0 & ~1u;
  pc.blocksX = (((area.x1 + 7u) & ~7u) - pc.originX) / 8u;
  pc.blocksY = (((area.y1 + 1u) & ~1u) - pc.originY) / 2u;
  pc.width = options.width;
  pc.height = options.height;
  pc.yStride = layout.yStride;
  pc.cStride = layout.cStride;
  pc.cbOffset = static_cast<uint32_t>(layout.cbOffset);
  pc.crOffset = static_cast<uint32_t>(layout.crOffset);
  vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipelines.planes);
  vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipelines.planesLayout, 0, 1, &slot.planesSet, 0, nullptr);
  vkCmdPushConstants(cmd, pipelines.planesLayout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(pc), &pc);
  vkCmdDispatch(cmd, (pc.blocksX + 7u) / 8u, (pc.blocksY + 7u) / 8u, 1);
  const VkBufferMemoryBarrier2 toHost = hostReadBarrier(slot.planes.buffer, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
  pipelineBarrier(cmd, nullptr, 0, &toHost, 1);
}

// One frame's commands: the images made ready (the rectangle started from the kept backdrop where
// the slot copies it), the meshes and the backdrop drawn, then resolved and read back.
void Renderer::Impl::record(Slot& slot, std::span<const Draw> draws, std::span<const gpu::DrawConstants> constants, std::span<const VkCullModeFlags> culls,
            const PixelRect& area) {
  VkCommandBuffer cmd = slot.cmd;
  VK_CHECK(vkResetCommandBuffer(cmd, 0));
  VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  VK_CHECK(vkBeginCommandBuffer(cmd, &begin));
  recordTargetsReady(slot, area);
  const VkRect2D rect{{int32_t(area.x0), int32_t(area.y0)}, {area.x1 - area.x0, area.y1 - area.y0}};
  recordPasses(slot, draws, constants, culls, rect);
  recordReadback(slot, area, rect);
  VK_CHECK(vkEndCommandBuffer(cmd));
}

// The barriers before the pass; where the slot copies the backdrop, the copy of it into the
// rectangle. A part of the image is redrawn: the rest is kept, so its layout is the real one.
void Renderer::Impl::recordTargetsReady(Slot& slot, const PixelRect& area) {
  const bool msaa = samples != VK_SAMPLE_COUNT_1_BIT;
  const auto colorStage = VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT;
  const bool encode = pipelines.encodes();  // implies msaa
  const Image& msaaColor = slot.msaaColor;
  const Image& resolved = slot.resolved;
  VkCommandBuffer cmd = slot.cmd;
  const bool whole = area == PixelRect{0, 0, options.width, options.height};
  const bool copyBackdrop = slot.copiesBackdrop();
  if (slot.backdropSource == Backdrop::DrawAndCopy) recordBackdropImage(slot);
  std::vector<VkImageMemoryBarrier2> before;
  const VkImageLayout resolvedBefore = whole ? VK_IMAGE_LAYOUT_UNDEFINED : slot.resolvedLayout;
  const Image& target = drawTarget(slot);
  if (copyBackdrop) {
    // The rectangle starts as the backdrop: the target becomes a copy destination first.
    before.push_back(imageBarrier(target.image, VK_IMAGE_ASPECT_COLOR_BIT,
                                  colorStage | VK_PIPELINE_STAGE_2_COPY_BIT | VK_PIPELINE_STAGE_2_RESOLVE_BIT,
                                  VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT, msaa ? VK_IMAGE_LAYOUT_UNDEFINED : resolvedBefore,
                                  VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT,
                                  targetAs(VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL)));
    pipelineBarrier(cmd, before.data(), static_cast<uint32_t>(before.size()));
    before.clear();
    VkImageCopy region{};
    region.srcSubresource = region.dstSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    region.srcOffset = region.dstOffset = {int32_t(area.x0), int32_t(area.y0), 0};
    region.extent = {area.x1 - area.x0, area.y1 - area.y0, 1};
    vkCmdCopyImage(cmd, backdropImage.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, target.image,
                   targetAs(VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL), 1, &region);
    before.push_back(imageBarrier(target.image, VK_IMAGE_ASPECT_COLOR_BIT, VK_PIPELINE_STAGE_2_COPY_BIT,
                                  VK_ACCESS_2_TRANSFER_WRITE_BIT, targetAs(VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL), colorStage,
                                  VK_ACCESS_2_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT,
                                  targetAs(VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL)));
  }
  if (encode)
    before.push_back(imageBarrier(resolved.image, VK_IMAGE_ASPECT_COLOR_BIT, VK_PIPELINE_STAGE_2_COPY_BIT, 0, resolvedBefore,
                                  VK_PIPELINE_STAGE_2_RESOLVE_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT,
                                  resolvedAs(VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL)));
  else if (msaa || !copyBackdrop)
    before.push_back(imageBarrier(resolved.image, VK_IMAGE_ASPECT_COLOR_BIT, VK_PIPELINE_STAGE_2_COPY_BIT, 0, resolvedBefore,
                                  colorStage, VK_ACCESS_2_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT,
                                  resolvedAs(VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL)));
  if (msaa && !copyBackdrop)
    before.push_back(imageBarrier(msaaColor.image, VK_IMAGE_ASPECT_COLOR_BIT, colorStage | VK_PIPELINE_STAGE_2_RESOLVE_BIT, 0,
                                  VK_IMAGE_LAYOUT_UNDEFINED,
                                  colorStage, VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL));
  before.push_back(depthBarrier());
  pipelineBarrier(cmd, before.data(), static_cast<uint32_t>(before.size()));
}

// The opaque and masked meshes, the backdrop behind them, and the blended ones over both (in a
// second pass through the sRGB view when the shaders encode: blending needs linear light).
void Renderer::Impl::recordPasses(const Slot& slot, std::span<const Draw> draws, std::span<const gpu::DrawConstants> constants,
                  std::span<const VkCullModeFlags> culls, const VkRect2D& rect) {
  const bool msaa = samples != VK_SAMPLE_COUNT_1_BIT;
  const auto colorStage = VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT;
  const bool encode = pipelines.encodes();  // implies msaa
  const Image& resolved = slot.resolved;
  VkCommandBuffer cmd = slot.cmd;
  const bool copyBackdrop = slot.copiesBackdrop();
  const Image& target = drawTarget(slot);
  const bool blends = pipelines.characterBlend && std::any_of(draws.begin(), draws.end(), [&](const Draw& d) {
    return meshes[d.mesh].alphaMode == AlphaMode::Blend && meshes[d.mesh].indexCount != 0;
  });
  const bool blendPass = encode && blends;
  VkRenderingAttachmentInfo color{VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO};
  color.imageView = encode ? target.rawView : target.view;
  color.imageLayout = targetAs(VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL);
  color.loadOp = copyBackdrop ? VK_ATTACHMENT_LOAD_OP_LOAD : VK_ATTACHMENT_LOAD_OP_CLEAR;
  color.storeOp = msaa && !encode ? VK_ATTACHMENT_STORE_OP_DONT_CARE : VK_ATTACHMENT_STORE_OP_STORE;
  color.clearValue.color = {{0.0f, 0.0f, 0.0f, slot.backdropSource == Backdrop::None ? 0.0f : 1.0f}};
  if (msaa && !encode) {
    color.resolveMode = VK_RESOLVE_MODE_AVERAGE_BIT;
    color.resolveImageView = resolved.view;
    color.resolveImageLayout = resolvedAs(VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL);
  }
  const VkRenderingAttachmentInfo depthAttachment =
      depthClearedAttachment(blendPass ? VK_ATTACHMENT_STORE_OP_STORE : VK_ATTACHMENT_STORE_OP_DONT_CARE);
  beginRendering(slot, rect, color, depthAttachment);
  auto drawMeshes = [&](AlphaMode mode) {
    VkPipeline bound = VK_NULL_HANDLE;
    for (size_t i = 0; i < draws.size(); ++i) {
      const GpuMesh& m = meshes[draws[i].mesh];
      if (m.alphaMode != mode || m.indexCount == 0) continue;
      const VkPipeline pipeline = mode == AlphaMode::Mask    ? pipelines.characterMask
                                  : mode == AlphaMode::Blend ? pipelines.characterBlend
                                  : m.plain                  ? pipelines.characterPlain
                                                             : pipelines.character;
      if (pipeline != bound) vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, bound = pipeline);
      vkCmdSetCullMode(cmd, culls[i]);
      const VkDeviceSize offset = 0;
      vkCmdBindVertexBuffers(cmd, 0, 1, &m.vertices.buffer, &offset);
      vkCmdBindIndexBuffer(cmd, m.indices.buffer, 0, VK_INDEX_TYPE_UINT32);
      vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, pipelines.layout, PROSODY_SET_MESH, 1, &m.set, 0, nullptr);
      vkCmdPushConstants(cmd, pipelines.layout, VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT, 0,
                         sizeof(gpu::DrawConstants), &constants[i]);
      vkCmdDrawIndexed(cmd, m.indexCount, 1, 0, 0, 0);
    }
  };
  drawMeshes(AlphaMode::Opaque);
  if (pipelines.characterMask) drawMeshes(AlphaMode::Mask);
  // The backdrop goes after the opaque meshes, at the far plane with a depth test, so the pixels
  // they cover never run its shader (with 1x; with MSAA llvmpipe shades them all); blended meshes
  // (hair cards, glasses) go over both. A copied backdrop is already there.
  if (slot.backdropSource == Backdrop::Draw) drawBackdrop(cmd);
  if (blendPass) {
    vkCmdEndRendering(cmd);
    const VkMemoryBarrier2 attachments{VK_STRUCTURE_TYPE_MEMORY_BARRIER_2, nullptr,
                                       colorStage | VK_PIPELINE_STAGE_2_LATE_FRAGMENT_TESTS_BIT,
                                       VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT | VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT,
                                       colorStage | VK_PIPELINE_STAGE_2_EARLY_FRAGMENT_TESTS_BIT,
                                       VK_ACCESS_2_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT |
                                           VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_READ_BIT};
    VkDependencyInfo dependency{VK_STRUCTURE_TYPE_DEPENDENCY_INFO};
    dependency.memoryBarrierCount = 1;
    dependency.pMemoryBarriers = &attachments;
    vkCmdPipelineBarrier2(cmd, &dependency);
    VkRenderingAttachmentInfo linear = color;
    linear.imageView = target.view;
    linear.loadOp = VK_ATTACHMENT_LOAD_OP_LOAD;
    VkRenderingAttachmentInfo depthKept = depthAttachment;
    depthKept.loadOp = VK_ATTACHMENT_LOAD_OP_LOAD;
    depthKept.storeOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
    beginRendering(slot, rect, linear, depthKept);
  }
  if (pipelines.characterBlend) drawMeshes(AlphaMode::Blend);
  vkCmdEndRendering(cmd);
}

// The resolve (a command of its own where the shaders encode), the Y'CbCr planes, and the
// rectangle made visible to the host: in place, or copied into the readback buffer.
void Renderer::Impl::recordReadback(Slot& slot, const PixelRect& area, const VkRect2D& rect) {
  const auto colorStage = VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT;
  const bool encode = pipelines.encodes();  // implies msaa
  const Image& msaaColor = slot.msaaColor;
  const Image& resolved = slot.resolved;
  VkCommandBuffer cmd = slot.cmd;
  const VkImageLayout resolvedEnd = hostRead ? VK_IMAGE_LAYOUT_GENERAL : VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL;
  VkImageLayout resolvedNow = resolvedAs(VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL);
  if (encode) {
    const VkImageMemoryBarrier2 toResolve =
        imageBarrier(msaaColor.image, VK_IMAGE_ASPECT_COLOR_BIT, colorStage, VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT,
                     VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL, VK_PIPELINE_STAGE_2_RESOLVE_BIT, VK_ACCESS_2_TRANSFER_READ_BIT,
                     VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL);
    pipelineBarrier(cmd, &toResolve, 1);
    VkImageResolve region{};
    region.srcSubresource = region.dstSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    region.srcOffset = region.dstOffset = {rect.offset.x, rect.offset.y, 0};
    region.extent = {rect.extent.width, rect.extent.height, 1};
    vkCmdResolveImage(cmd, msaaColor.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, resolved.image,
                      resolvedAs(VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL), 1, &region);
    resolvedNow = resolvedAs(VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL);
  }
  VkPipelineStageFlags2 resolvedBy = encode ? VK_PIPELINE_STAGE_2_RESOLVE_BIT : colorStage;
  const VkAccessFlags2 resolvedWrite = encode ? VK_ACCESS_2_TRANSFER_WRITE_BIT : VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT;
  if (options.yuvPlanes) {
    recordPlanes(slot, area, resolvedBy, resolvedWrite, resolvedNow);
    resolvedBy |= VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT;
    resolvedNow = planesReadLayout();
  }
  if (hostRead) {
    // The host reads the image itself after the fence; the rest of it is this slot's last frame.
    const VkImageMemoryBarrier2 toHost = imageBarrier(resolved.image, VK_IMAGE_ASPECT_COLOR_BIT, resolvedBy, resolvedWrite,
                                                      VK_IMAGE_LAYOUT_GENERAL, VK_PIPELINE_STAGE_2_HOST_BIT,
                                                      VK_ACCESS_2_HOST_READ_BIT, VK_IMAGE_LAYOUT_GENERAL);
    pipelineBarrier(cmd, &toHost, 1);
    slot.resolvedLayout = VK_IMAGE_LAYOUT_GENERAL;
    return;
  }

  VkImageMemoryBarrier2 toCopy = imageBarrier(resolved.image, VK_IMAGE_ASPECT_COLOR_BIT, resolvedBy, resolvedWrite, resolvedNow,
                                              VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_READ_BIT, resolvedEnd);
  pipelineBarrier(cmd, &toCopy, 1);
  // Only the redrawn rectangle travels; the readback buffer keeps the rest from the slot's last frame.
  VkBufferImageCopy region{};
  region.bufferOffset = (VkDeviceSize(area.y0) * options.width + area.x0) * bytesPerPixel(options.format);
  region.bufferRowLength = options.width;
  region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
  region.imageOffset = {int32_t(area.x0), int32_t(area.y0), 0};
  region.imageExtent = {rect.extent.width, rect.extent.height, 1};
  slot.resolvedLayout = resolvedEnd;
  vkCmdCopyImageToBuffer(cmd, resolved.image, resolvedEnd, slot.readback.buffer, 1, &region);
  const VkBufferMemoryBarrier2 toHost = hostReadBarrier(slot.readback.buffer, VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT);
  pipelineBarrier(cmd, nullptr, 0, &toHost, 1);
}

}  // namespace prosody::render
